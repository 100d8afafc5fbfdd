"""Configuration of the modified ACT baseline (Table I, row "ACT [22] (modified)")."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Literal, get_args

from mgu_policy.config_base import (
    ActionNormalisation,
    Encoder,
    LRSchedule,
    PolicyConfig,
    check,
    check_action_normalisation,
    check_lr_schedule,
    config_to_dict,
    renamed_fields,
)
from mgu_policy.config_types import checked_config

TaskConditioning = Literal["concat", "token", "both"]


@dataclass
class ACTConfig(PolicyConfig):
    """Action Chunking with Transformers (Zhao et al., 2023), modified as in the paper's §V-A.

    Inputs are the three camera images and the 5-D task one-hot only: no joint state (the
    paper withholds proprioception from every model), so ACT's proprio token is gone.

    Data flow (training; at test time z = 0 and the style encoder is not run)::

        a[t:t+k] ──► style encoder [CLS, a_t .. a_t+k-1] ──► mu, logvar ──► z (32-D)
        image_cam ──► ConvBackbone_cam (own weights per camera) ──► 3x4 grid (3x3 for top)
                  ──► concat task one-hot at every cell ──► linear ──► + pos(row, col, cam)
        [z token, task token, 33 image tokens] ──► transformer encoder (4 layers)
        k learned queries ──► transformer decoder (2 layers, cross-attention) ──► a_hat[t:t+k]
        loss = L1(a_hat, a) over real steps + kl_weight * KL(q(z | a) || N(0, I))

    Choices and departures from the paper and from ACT, and why:

    - Backbone: ACT runs an ImageNet ResNet18 per camera (one instance reused for every camera
      in the released code) on 480x640 images. At 48x64 a ResNet18 leaves a 2x2 map, so every
      camera gets its *own* residual CNN trained from scratch: four stride-2 stages with
      ``backbone_channels`` (32, 64, 128, 128), one residual block each, GroupNorm (batch
      independent, so one-frame inference matches training). Stride 16 gives 3x4 cells (3x3
      for ``top``), 33 image tokens. Stride 8 (6x8 cells, 132 tokens) made the transformer
      8x and a training step 4x slower (5.6 s against 1.4 s for 160 samples on 2 cores).
    - Task label (§V-A): the one-hot is concatenated to the features of every image cell
      before the per-camera projection to ``dim_model`` (the paper's wording), and a learned
      task token joins the encoder input as well (``task_conditioning="both"``), so attention
      has one place to read the task from. ``"concat"`` alone is the literal paper variant.
    - Size: ACT's dim 512 / 8 heads / ff 3200 / 4 encoder + 7 decoder layers (~80 M
      parameters) becomes ``dim_model`` 128 / 8 heads / ff 512 / 4 + 2 layers (~5 M, of which
      2.8 M in the three backbones) for a 2-core CPU and 160 training episodes. The decoder
      really runs all ``n_decoder_layers``: the released ACT returns after the first of its
      7 (act#25, act#52) and LeRobot sets 1; 2 costs little with 15 queries.
    - Transformer layers: torch's pre-norm layers (GELU, dropout 0.1, final LayerNorm) with
      positional embeddings added once at the input; ACT adds them to queries and keys in
      every post-norm layer (DETR style). Pre-norm trains stably without warm-up; the
      shared recipe has one anyway (``warmup_steps`` 50, below).
    - Style encoder: ``n_vae_encoder_layers`` 4 over [CLS, a_t .. a_t+k-1] (padded steps
      masked from attention), 32-D latent, ``kl_weight`` (beta) 10, all as ACT.
    - Chunk size: ACT uses k = 100 for 400-step episodes (a quarter of the episode); ours have
      60 steps, so k = 15 by the same ratio, and the tuning sweep kept it (below).
    - Tuning (``scripts/tune_act.sh``): chunk size 5 / 15 / 30 at dim 128, and dim 256
      (ff 1024) at k = 15, each trained 100 epochs with closed-loop checkpoint selection and
      scored on the tuning seeds (never the evaluation seeds). k = 15 / dim 128 scored best
      and is the default: a best guess from few rollouts, not a proven optimum. Validation
      loss did not predict closed-loop success (across k it is not even comparable). The
      scores, intervals and losses are in ``results/act_tuning.md``. Training length: at
      epoch 100 the k = 15 run had only begun to succeed in closed-loop selection, so Table I
      trains ACT longer than the MGU rows, which ran the paper's hyperparameters untuned.
      A larger sweep (lr, layers, kl_weight) did not fit this CPU budget.
    - Samples: a batch is 20 whole sequences; ``forward`` draws ``samples_per_sequence`` = 2
      distinct real steps per sequence (ACT draws one per episode per epoch), i.e. 40 samples
      per optimiser step, and builds each target a[t:t+k] with a validity mask: steps past
      the episode's end add nothing, the L1 is averaged over the valid entries. Two rather
      than more per sequence: at a fixed time budget more, smaller steps. Validation (eval
      mode) uses the fixed steps 0, 10, ..., 50 (``eval_stride`` 10) of every sequence:
      120 chunks for 20 validation episodes, the same ones every epoch (~0.1 s).
    - Inference: temporal ensembling, a new chunk every step, w_i = exp(-m i) with
      m = ``ensemble_decay`` = 0.01 and i = 0 for the oldest prediction (ACT's choice);
      ``temporal_ensemble=False`` executes each chunk open loop, querying every k steps.
    - Optimiser: AdamW, ``weight_decay`` 1e-4 as ACT; ``lr`` 1e-4 rather than ACT's 1e-5
      since nothing is pretrained here; batch 20 sequences as the paper. ``lr_schedule``,
      ``warmup_steps`` and ``lr_final_fraction`` are the MGU config's (see
      :func:`mgu_policy.training.schedule.lr_at`), since the training loop is shared, and so are their
      defaults and ``epochs``: the recipe of every row (``results/recipe.md``), 50 warm-up
      steps, then a half cosine to 1 % over 150 epochs = 1200 steps of 40 samples. The
      first sittings' Table I ran 200 epochs at a constant lr (``--act-epochs 200``).
    - Augmentation: the same fields, kinds and amounts as the multi-view gating unit (MGU)
      rows (:class:`mgu_policy.config_base.PolicyConfig`: crop up to 3 px, brightness x
      U(0.8, 1.2), one view blanked with probability 0.2, target noise std 0.01), so that the
      comparison isolates the model; ACT itself used none. ACT uses 2 of each sequence's 60
      frames, so the training loop augments only those samples (``ACTPolicy.training_view``
      gives them to it as one-frame sequences; 30x fewer frames to crop), with the same
      :func:`mgu_policy.training.augment.augment_batch` as every model. Checkpoints written
      with the former ``aug_`` names load as these.
    - ``encoder`` (the aiming study's option, as :class:`mgu_policy.mgu.config.MGUConfig`'s):
      ``paper`` is this backbone as it is (the default, Table I's row); ``coords`` appends the
      pixel's x and y to every image as two input channels; ``keypoints`` also takes
      ``num_keypoints`` spatial soft-argmax keypoints of each camera's first stage map (half
      the image's resolution) and adds each as one more token (its (x, y) projected, plus a
      learned embedding of the keypoint's index and the camera's).
    """

    model: str = "act"

    # architecture
    backbone_channels: tuple[int, ...] = (32, 64, 128, 128)
    backbone_blocks: int = 1
    dim_model: int = 128
    n_heads: int = 8
    dim_feedforward: int = 512
    n_encoder_layers: int = 4
    n_decoder_layers: int = 2
    n_vae_encoder_layers: int = 4
    latent_dim: int = 32
    dropout: float = 0.1
    task_conditioning: TaskConditioning = "both"
    chunk_size: int = 15
    encoder: Encoder = "paper"
    num_keypoints: int = 16

    # loss and sampling
    kl_weight: float = 10.0
    samples_per_sequence: int = 2
    eval_stride: int = 10

    # inference
    temporal_ensemble: bool = True
    ensemble_decay: float = 0.01

    # training
    lr: float = 1e-4
    lr_schedule: LRSchedule = "cosine"
    warmup_steps: int = 50
    lr_final_fraction: float = 0.01
    action_normalisation: ActionNormalisation = "global"  # as MGUConfig's
    batch_size: int = 20
    epochs: int = 150
    weight_decay: float = 1e-4

    def __post_init__(self) -> None:
        self.backbone_channels = tuple(int(c) for c in self.backbone_channels)
        check(self.model == "act", f"model must be 'act' for ACTConfig, got {self.model!r}")
        stride = 2 ** len(self.backbone_channels)
        self.check_shared(stride, f"the backbone stride for {len(self.backbone_channels)} stages")
        check(len(self.backbone_channels) >= 1 and min(self.backbone_channels) >= 1,
               f"backbone_channels must be >= 1 positive ints, got {self.backbone_channels}")
        for name in ("dim_model", "n_heads", "dim_feedforward",
                     "n_encoder_layers", "n_decoder_layers", "n_vae_encoder_layers",
                     "latent_dim", "chunk_size", "samples_per_sequence", "eval_stride",
                     "batch_size", "num_keypoints"):
            check(getattr(self, name) >= 1, f"{name} must be >= 1, got {getattr(self, name)}")
        check(self.dim_model % self.n_heads == 0,
               f"dim_model ({self.dim_model}) must be divisible by n_heads ({self.n_heads})")
        for name in ("backbone_blocks", "epochs", "kl_weight", "ensemble_decay", "weight_decay"):
            check(getattr(self, name) >= 0, f"{name} must be >= 0, got {getattr(self, name)}")
        check(self.task_conditioning in get_args(TaskConditioning),
               f"task_conditioning must be one of {get_args(TaskConditioning)}, "
               f"got {self.task_conditioning!r}")
        check(self.encoder in get_args(Encoder),
               f"encoder must be one of {get_args(Encoder)}, got {self.encoder!r}")
        check(0.0 <= self.dropout < 1.0, f"dropout must be in [0, 1), got {self.dropout}")
        check(self.lr > 0, f"lr must be > 0, got {self.lr}")
        check_lr_schedule(self)
        check_action_normalisation(self)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (tuples become lists)."""
        return config_to_dict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ACTConfig:
        """Rebuild from :meth:`to_dict`'s output; unknown keys and values of the wrong kind
        raise a ValueError (see :func:`mgu_policy.config_types.check_field_types`)."""
        return checked_config(cls, renamed_fields(data))

    @classmethod
    def from_json(cls, text: str) -> ACTConfig:
        return cls.from_dict(json.loads(text))
