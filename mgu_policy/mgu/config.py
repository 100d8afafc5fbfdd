"""Configuration of the multi-view gating unit (MGU) policy family, saved as JSON."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

from mgu_policy.config_base import (  # noqa: F401  (config_to_dict, save_config: re-exported for callers)
    ActionNormalisation,
    Encoder,
    LRSchedule,
    PolicyConfig,
    check,
    check_action_normalisation,
    check_lr_schedule,
    config_to_dict,
    save_config,
)

Fusion = Literal["mgu", "uniform", "concat"]
MissingView = Literal["blank", "renormalise"]
KLReduction = Literal["sum", "mean"]
KLReading = Literal["literal", "keep_direction", "per_entry", "free_bits"]
LayoutStage = Literal["hidden", "fused", "views", "views_shared"]
StepWeighting = Literal["none", "per_step", "keyframe"]
ActionBaseline = Literal["none", "task_step_mean", "task_step_layout"]


@dataclass
class MGUConfig(PolicyConfig):
    """Every setting of one MGU-family model (the six non-ACT rows of Table I, and the other
    MGU variants of :mod:`mgu_policy.rows`).

    Values given by the paper (Sections III, IV-C, IV-D): latent_dim 16, gru_hidden 64,
    lambda1 = lambda2 = 3e3, lambda3 = 10, kl_clip (alpha) 1.0, future_offset (F) 4, AdamW with
    lr 0.002, batch 20, three conv + three fully connected layers per view encoder, a one-hidden-
    layer MLP gate. Choices where the paper is silent, made here and measured on 2 CPU cores:

    - Encoder: conv 4x4 stride 2 padding 1 with ``encoder_channels`` (8, 16, 32), ReLU; FC
      sizes ``encoder_fc`` (128, 64) then 2 x latent_dim. h_{t-1} joins at the first FC layer.
      Variance = softplus(raw) + ``min_variance`` (softplus is smooth and cannot overflow).
      (16, 32, 32) channels cost 1.8x more time per step on CPU (the first layer's width
      dominates); the narrower stack keeps a full training run within 30 min on 2 cores.
    - Gate: ``gate_hidden`` 64 ReLU units. ``uniform`` fusion uses the same MLP inputs but emits
      one logit per view, shared by all latent dimensions. ``concat`` feeds [z^1..z^N] to the GRU;
      its KL term compares each view with the equal-weight average distribution.
    - Action heads: one hidden layer of ``head_hidden`` (64) ReLU units each.
    - Test-time sampling: none; every latent is its distribution's mean at inference (eval
      mode), the samples are drawn only while training.
    - Missing camera at inference (``missing_view``): ``blank`` feeds an all-zero frame, the
      same thing the occlusion augmentation shows in training (default); ``renormalise`` also
      zeroes that view's gate weight and renormalises the others (MGU and uniform fusion only).
    - Loss: Eq. (12) is averaged (not summed) over valid steps and the batch; with AdamW this
      is the same objective up to a constant. The KL of Eq. (11) is the true KL of the 16-D
      diagonal Gaussians, one entry per (view, dimension), summed over both and bounded per
      step as ``kl_reading`` says (K = the summed KL, alpha = ``kl_clip``):

      - ``literal``: min(K, alpha), Eq. (11) as written. Once K passes alpha on a step the
        term is constant there and its gradient is zero.
      - ``keep_direction``: K * min(1, alpha / K) with the factor held constant (detached):
        the same value as ``literal``, but above alpha the gradient is (alpha / K) * dK, the
        KL's direction scaled down, not removed.
      - ``per_entry``: sum over (view, dimension) of min(KL_entry, alpha / (V * D)): the bound
        spread evenly over the V * D entries, so the all-clipped total is alpha. An entry's
        gradient is zero once it passes its share; the others still pull.
      - ``free_bits``: max(K, alpha): no gradient while K is below alpha (the "free" budget),
        dK above it; the reverse of the literal clip.

      ``literal`` and ``keep_direction`` have the same value everywhere; ``per_entry`` is at
      most that (equal while every entry is within its share); ``free_bits`` is at least
      alpha. The default is ``keep_direction``, chosen by the pre-registered rule of the
      recipe study (results/recipe.md): the only reading whose term stays active without
      costing the action loss; the literal clip passes no gradient after the first epochs.
      The ``proposed_literal`` variant pins ``literal``, Eq. (11) as written.
      ``kl_reduction="mean"`` divides every KL by D = 16 before the bound (each entry, for
      ``per_entry``); an option, not the paper's KL.
    - Bounded latents (issue #13's reading (e): the literal clip on latents that cannot drift
      far), by config alone: ``min_variance`` floors every view variance (1e-4 by default;
      a larger floor, e.g. 0.01, caps the (mean difference)^2 / variance part of the KL),
      and ``latent_mean_bound`` B > 0 maps every view mean through B * tanh(mean / B), so
      |mean| < B (0, the default, leaves the means free). Both are part of the model, applied
      at inference and in the exported graph as well.
    - Reconstruction (``recon``): one decoder per view mirroring its encoder (FC to the last
      conv grid, three 4x4 stride-2 transposed convs, sigmoid) from the sampled z^n; loss
      ``recon_weight`` (1e3) x sum over views of the per-pixel MSE on [0, 1] images, chosen
      so it starts at a size comparable to the action terms, as the paper chose its lambdas.
      Only every ``recon_every``-th (4th) step is decoded: full-resolution decoding of all 60
      frames tripled the step time on CPU; one frame in four keeps the recon rows at about
      1.1-1.2x the time of ``proposed``.
    - Training: ``epochs`` 150, i.e. 1200 AdamW steps on 160 sequences, the recipe study's
      (``results/recipe.md``, issue #13): 300 epochs scored +7 on the tuning seeds, under
      its 10-point bar, and began to overfit 32 demonstrations per task. ``weight_decay`` 0.01
      (AdamW default), no gradient clipping; the loss is checked for NaN/inf at every step.
    - Learning rate (:func:`mgu_policy.training.schedule.lr_at`, per optimiser step): a linear warm-up
      over ``warmup_steps`` (50, at most a quarter of the run; 0: none) up to ``lr``, then
      ``lr_schedule`` ``cosine`` (the default, the recipe study's), a half cosine from ``lr``
      at the end of the warm-up to ``lr * lr_final_fraction`` (0.01) at the run's last step
      (epochs x batches per epoch), or ``constant`` (the paper's single lr; Table I of the
      first sittings). Raising ``epochs`` on resume re-times the cosine from that point on.
    - Action targets (``action_normalisation``, :func:`mgu_policy.training.data.action_stats`):
      ``global`` z-scores each joint over every training step of every task (the default);
      ``within_task`` divides by the pooled within-task std instead (the waist's global std is
      mostly the difference between tasks); ``raw`` keeps radians (metres for the gripper).
    - Augmentation (training batches only; the fields are :class:`PolicyConfig`'s, shared with
      ACT): crops, brightness and occlusion drawn per sequence and view, the same for every
      frame (brightness in 1/64 fixed-point steps), the occluded view all zeros for the whole
      sequence, and ``target_noise_std`` on the target actions; the random shift pads each view
      (edge pixels repeated) and crops back at a random offset: a translation without the
      crop's change of scale (DrQ's augmentation).

    Options of the aiming study (``results/encoders.md``, issue #34); each default is the
    paper's model, so Table I's rows are unchanged:

    - ``encoder`` (:data:`mgu_policy.mgu.encoders.ENCODERS`): ``paper`` (default), ``coords``
      (coordinate channels on the input) or ``keypoints`` (coordinate channels plus
      ``num_keypoints`` spatial soft-argmax keypoints of the first convolution map); see
      :class:`mgu_policy.mgu.encoders.ViewEncoder`.
    - ``sample_latents`` (True, the paper's): draw z^n_t and z_t while training; False trains
      on the means too (deterministic latents; the KL term still compares the Gaussians).
    - ``layout_weight`` (0: off) x the MSE of a linear read-out of the scene's layout from
      ``layout_stage`` (``hidden``: h_t; ``fused``: the fused latent mean; ``views``: every
      view's latent mean, one read-out each; ``views_shared``: every view's latent mean through
      one read-out for all views, so that a latent dimension means the same in every view and
      keeps that meaning when the gate mixes it across views), at every real step (with
      ``layout_steps`` > 0 only at the episode's steps before that one: the layout asked for
      while the policy aims, the latents left to the action after the grasp), and with
      ``layout_columns`` (task name -> the target columns that task's episodes count; a task not
      named counts all ``layout_dim``) only the columns listed for the episode's task: its own
      object and goal, say, instead of all six objects (`mgu train --set layout_columns=task_own`
      fills it from ``kitchen_sim.layout_targets.task_own_columns``). The
      ``layout_dim`` targets are object positions computed from the stored simulator state at
      training time only (privileged labels, standardised over the training split); the
      read-out is not used at inference and is not exported, unless ``layout_to_head``: then
      both action heads read [h_t, the read-out's layout estimate] (``layout_stage`` must be
      ``hidden``), so the layout the GRU state holds reaches the command as a ready feature; the
      read-out then is part of the policy at inference and in the export. A run trained with it
      says so in its name.
    - ``step_weighting`` (``none``, the paper's: every step and joint counts the same in the
      action terms); ``per_step`` weights each (task, step, joint) by the inverse of its
      variance across the task's training episodes (normalised units, floored at
      ``step_weight_floor``, 0.01), scaled to mean 1 over the training split
      (:func:`mgu_policy.training.weighting.step_weights`). The action loss is otherwise dominated by the
      steps where the motion differs most between episodes for any reason; this makes every
      step's across-episode difference (where the layout shows) count alike. ``keyframe``
      weights each step of each episode by how far its action is from the linear extrapolation
      of the two before, 2 a_{t-1} - a_{t-2} (normalised units, squared, floored at
      ``step_weight_floor`` times its mean, mean 1; :func:`mgu_policy.training.weighting.keyframe_weights`):
      the steps a policy cannot get by continuing its own motion count most (after Wen et al.,
      "Keyframe-focused visual imitation learning", 2021, against the copycat shortcut).
      Training only: the command is still the absolute target.
    - ``train_window`` (0: the whole episode, the paper's): each training sequence is a random
      window of that many steps (:func:`mgu_policy.training.data.crop_windows`), preceded by up to
      ``window_warmup`` (8) steps that run the recurrence from h = 0 without a loss (the
      recurrent state's warm-up; a window at the episode's start has none, as at test time).
      A step then costs about (window + warm-up) / 60 of a whole episode's frames.
    - ``pretrain_steps`` (0: none): before the first epoch of a new run, the view encoders
      (convolutions and the image part of the first FC layer) learn to read the 14-number
      layout from ``pretrain_layouts`` (2,000) freshly rendered layouts, one frame each
      (:mod:`mgu_policy.training.pretrain`; batches of ``pretrain_batch`` frames, the run's crop, shift
      and brightness, no occlusion), then the policy trains from those weights. Privileged
      labels, like ``layout_weight``; the frames are rendered by the top floor (`mgu train`).
    - ``action_baseline`` (``none``, the paper's): ``task_step_mean`` makes both heads predict
      the residual to the task's mean action at that step of the episode (normalised units,
      over the training split's episodes; :mod:`mgu_policy.mgu.baseline`), the policy
      counting its own steps from ``reset``: the mean motion comes from the table, the network
      learns only how an episode departs from it. The table is as long as the training
      split's longest episode (steps past it repeat its last row) and lives in the checkpoint.
      ``task_step_layout`` (**privileged labels**; needs ``layout_weight`` > 0) adds to that a
      per-(task, step) linear map of the layout, fitted by ridge on the training split
      (:func:`mgu_policy.mgu.baseline.task_step_layout_fit`), applied to a read-out of h_t of its
      own (``baseline_readout``, trained by the layout term at ``layout_weight``, whatever
      ``layout_stage`` says, and detached in the baseline): the privileged open-loop reference's
      map (``research/layout_replay.py``), fed with what the policy reads from its images. The
      read-out and the map are part of the policy at inference and export.
    - ``frozen_encoder_epoch`` (0: never): from that epoch on the view encoders' image part
      (convolutions, keypoints, the image part of the first FC layer) is frozen and its outputs
      for ``feature_copies`` (8) augmented copies of every frame are computed once; every later
      step trains the rest of the model on them (:mod:`mgu_policy.training.cached_features`), at
      about a tenth of the cost of a step on images. With ``recon`` the reconstruction term trains
      in the image phase only (the cached phase has no frames to reconstruct).
    - ``compile_recurrence`` (False): in that cached-feature phase, run the recurrence through
      ``torch.compile`` (about three times faster a step on a CPU; needs a C++ compiler; the first
      compile on a machine takes minutes and is cached on disk after; each batch shape and the
      validation pass compile once). Its values equal the uncompiled recurrence's to float
      rounding, not bit for bit. Needs deterministic latents and whole sequences.
    - ``ema_decay`` (0: off): keep an exponential moving average of the weights, decay d per
      optimiser step (:class:`mgu_policy.training.weight_average.WeightAverage`); training steps
      on the live weights, and validation, the closed-loop checks and the saved ``best`` and
      ``last`` checkpoints use the average (as Diffusion Policy and LeRobot do).
    - ``hidden_reset_prob`` (0: never, the paper's): in training only, before each step of each
      sequence the recurrent state h_{t-1} is set to zero with this chance (drawn from the run's
      data generator; :func:`mgu_policy.training.data.hidden_resets`), so that step and those
      after it must act from the frames they see rather than from how many steps have passed:
      a policy that closes the gripper at the demonstrations' usual step, whatever the layout,
      has learnt the clock. Validation, rollouts and the exported model never reset.
    """

    model: str = "mgu"

    # architecture
    latent_dim: int = 16
    gru_hidden: int = 64
    fusion: Fusion = "mgu"
    gate_hidden: int = 64
    encoder_channels: tuple[int, int, int] = (8, 16, 32)
    encoder_fc: tuple[int, int] = (128, 64)
    head_hidden: int = 64
    min_variance: float = 1e-4
    latent_mean_bound: float = 0.0
    recon: bool = False
    missing_view: MissingView = "blank"
    encoder: Encoder = "paper"
    num_keypoints: int = 16
    sample_latents: bool = True

    # loss
    lambda1: float = 3e3
    lambda2: float = 3e3
    lambda3: float = 10.0
    kl_clip: float = 1.0
    use_kl: bool = True
    kl_reduction: KLReduction = "sum"
    kl_reading: KLReading = "keep_direction"
    recon_weight: float = 1e3
    recon_every: int = 4
    future_offset: int = 4
    layout_weight: float = 0.0
    layout_stage: LayoutStage = "hidden"
    layout_dim: int = 14
    layout_to_head: bool = False
    layout_steps: int = 0
    layout_columns: dict[str, tuple[int, ...]] = field(default_factory=dict)
    step_weighting: StepWeighting = "none"
    step_weight_floor: float = 0.01
    action_baseline: ActionBaseline = "none"
    frozen_encoder_epoch: int = 0
    feature_copies: int = 8
    compile_recurrence: bool = False

    # training
    lr: float = 2e-3
    lr_schedule: LRSchedule = "cosine"
    warmup_steps: int = 50
    lr_final_fraction: float = 0.01
    action_normalisation: ActionNormalisation = "global"
    batch_size: int = 20
    epochs: int = 150
    weight_decay: float = 0.01
    ema_decay: float = 0.0
    hidden_reset_prob: float = 0.0
    train_window: int = 0
    window_warmup: int = 8
    pretrain_steps: int = 0
    pretrain_layouts: int = 2000
    pretrain_batch: int = 64

    def __post_init__(self) -> None:
        self.encoder_channels = tuple(self.encoder_channels)
        self.encoder_fc = tuple(self.encoder_fc)
        check(self.model == "mgu", f"model must be 'mgu' for MGUConfig, got {self.model!r}")
        self.check_shared(8, "the view encoder's smallest input")
        for name in ("latent_dim", "gru_hidden", "gate_hidden", "head_hidden",
                     "batch_size", "future_offset", "recon_every", "num_keypoints", "layout_dim",
                     "pretrain_layouts", "pretrain_batch"):
            check(getattr(self, name) >= 1, f"{name} must be >= 1, got {getattr(self, name)}")
        check(self.epochs >= 0, f"epochs must be >= 0, got {self.epochs}")
        check(self.fusion in get_args(Fusion),
               f"fusion must be one of {get_args(Fusion)}, got {self.fusion!r}")
        check(self.missing_view in get_args(MissingView),
               f"missing_view must be one of {get_args(MissingView)}, got {self.missing_view!r}")
        check(self.kl_reduction in get_args(KLReduction),
               f"kl_reduction must be one of {get_args(KLReduction)}, got {self.kl_reduction!r}")
        check(self.kl_reading in get_args(KLReading),
               f"kl_reading must be one of {get_args(KLReading)}, got {self.kl_reading!r}")
        check_lr_schedule(self)
        check_action_normalisation(self)
        check(self.encoder in get_args(Encoder),
               f"encoder must be one of {get_args(Encoder)}, got {self.encoder!r}")
        check(not self.layout_to_head or (self.layout_weight > 0 and self.layout_stage == "hidden"),
               "layout_to_head needs the layout read-out on h_t: layout_weight > 0 and layout_stage='hidden'")
        check(self.step_weighting in get_args(StepWeighting),
               f"step_weighting must be one of {get_args(StepWeighting)}, got {self.step_weighting!r}")
        check(self.action_baseline in get_args(ActionBaseline),
               f"action_baseline must be one of {get_args(ActionBaseline)}, got {self.action_baseline!r}")
        check(self.action_baseline != "task_step_layout" or self.layout_weight > 0,
              "action_baseline='task_step_layout' reads the layout from h_t: set layout_weight > 0 as well")
        check(self.frozen_encoder_epoch >= 0, f"frozen_encoder_epoch must be >= 0, got {self.frozen_encoder_epoch}")
        check(self.feature_copies >= 1, f"feature_copies must be >= 1, got {self.feature_copies}")
        if self.compile_recurrence:
            check(self.frozen_encoder_epoch > 0,
                  "compile_recurrence compiles the cached-feature phase: set frozen_encoder_epoch > 0 as well")
            check(not self.sample_latents, "compile_recurrence: a compiled graph draws the latents' noise from its "
                  "own generator, not torch's: set sample_latents=false (or train uncompiled)")
            check(self.train_window == 0, "compile_recurrence compiles one graph per sequence length: windows "
                  "(train_window) of varying length would recompile; train whole sequences")
        check(self.step_weight_floor > 0, f"step_weight_floor must be > 0, got {self.step_weight_floor}")
        self.layout_columns = {task: tuple(columns) for task, columns in self.layout_columns.items()}
        check_layout_columns(self)
        check(self.layout_stage in get_args(LayoutStage),
               f"layout_stage must be one of {get_args(LayoutStage)}, got {self.layout_stage!r}")
        check(not (self.missing_view == "renormalise" and self.fusion == "concat"),
               "missing_view='renormalise' needs a gate (fusion 'mgu' or 'uniform'), got 'concat'")
        check(len(self.encoder_channels) == 3 and min(self.encoder_channels) >= 1,
               f"encoder_channels must be 3 positive ints, got {self.encoder_channels}")
        check(len(self.encoder_fc) == 2 and min(self.encoder_fc) >= 1,
               f"encoder_fc must be 2 positive ints, got {self.encoder_fc}")
        for name in ("lambda1", "lambda2", "lambda3", "recon_weight", "weight_decay",
                     "latent_mean_bound", "layout_weight", "layout_steps", "train_window", "window_warmup",
                     "pretrain_steps"):
            check(getattr(self, name) >= 0, f"{name} must be >= 0, got {getattr(self, name)}")
        check(0.0 <= self.ema_decay < 1.0, f"ema_decay must be in [0, 1) (0: no weight average), got {self.ema_decay}")
        check(0.0 <= self.hidden_reset_prob < 1.0,
              f"hidden_reset_prob must be in [0, 1) (0: never reset h), got {self.hidden_reset_prob}")
        check(self.kl_clip > 0, f"kl_clip (alpha) must be > 0, got {self.kl_clip}")
        check(self.min_variance > 0, f"min_variance must be > 0, got {self.min_variance}")
        check(self.lr > 0, f"lr must be > 0, got {self.lr}")


def check_layout_columns(c: MGUConfig) -> None:
    """``layout_columns`` names tasks of ``task_names`` and, for each, distinct columns of the
    ``layout_dim`` targets, at least one.

    Raises:
        ValueError: naming the task or the column and what is allowed.
    """
    for task, columns in c.layout_columns.items():
        check(task in c.task_names, f"layout_columns names the task {task!r}, which is not one of "
              f"task_names {list(c.task_names)}")
        check(len(columns) >= 1 and len(set(columns)) == len(columns),
              f"layout_columns[{task!r}] must list distinct target columns, at least one, got {list(columns)}")
        check(all(isinstance(i, int) and 0 <= i < c.layout_dim for i in columns),
              f"layout_columns[{task!r}] must be columns 0..{c.layout_dim - 1} of the layout targets, "
              f"got {list(columns)}")
