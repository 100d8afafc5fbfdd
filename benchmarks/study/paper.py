"""The paper's real-robot Table I (Igarashi & Murata), successes out of 10 per task."""

from __future__ import annotations

TASK_ORDER = ("lid_opening", "pan_transport", "ball_transport", "lid_closing", "lid_transport")

PAPER_TABLE1 = {
    "proposed": (9, 9, 5, 10, 9),
    "act": (5, 9, 4, 7, 8),
    "concat_kl": (6, 8, 4, 6, 8),
    "uniform_kl": (3, 8, 3, 6, 7),
    "mgu_recon": (6, 7, 3, 3, 4),
    "mgu_kl_recon": (6, 7, 3, 10, 8),
    "mgu_only": (5, 8, 4, 7, 10),
}

ROW_LABELS = {
    "proposed": "Proposed (MGU + KL alignment)",
    "act": "ACT (modified)",
    "concat_kl": "Concatenation + KL alignment",
    "uniform_kl": "Uniform Gate + KL alignment",
    "mgu_recon": "MGU + Reconstruction",
    "mgu_kl_recon": "MGU + KL alignment + Reconstruction",
    "mgu_only": "MGU only",
    "proposed_literal": "Proposed, Eq. (11) as written",
    "expert": "Scripted expert (privileged)",
    "random": "Random actions",
}
