"""The paper's numbers and settings the evaluation is compared against (SPEC §7).

Data only, no logic: the seven Table I rows with the paper's Q_s5 / Q_e5 (mean ± std
over 5 seeds) per environment, its N̄_roll per method, the four policy variants of
Figs. 5–6 and their disturbance settings. The row and variant names are the directory
names of the results tree (``docs/results-schema.md``): ``table1/<Env>/<row>/``
and ``fig5/<Env>/<variant>/``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "ENV_LABELS",
    "PAPER_ENVS",
    "PAPER_ENV_IDS",
    "PAPER_N_ROLL",
    "PAPER_ROWS",
    "PAPER_SEEDS",
    "PAPER_TABLE1",
    "PAPER_TRAIN_SIGMA",
    "PAPER_VARIANTS",
    "PaperCell",
    "PaperRow",
    "PaperVariant",
    "env_short",
]

#: The four environments in the paper's column order (Catch, VPush, UPush, Scoop).
PAPER_ENV_IDS: tuple[str, ...] = (
    "codesign/Catch-v0",
    "codesign/VPush-v0",
    "codesign/PandaUPush-v0",
    "codesign/Scoop-v0",
)


def env_short(env_id: str) -> str:
    """The results tree's env folder name: ``"codesign/VPush-v0"`` → ``"VPush"``.

    A name that is already short is returned unchanged.
    """
    return env_id.split("/")[-1].split("-v")[0]


#: :data:`PAPER_ENV_IDS` as the results tree's folder names.
PAPER_ENVS: tuple[str, ...] = tuple(env_short(e) for e in PAPER_ENV_IDS)
#: The paper's column headings ("UPush" for the Panda environment).
ENV_LABELS: dict[str, str] = {
    "Catch": "Catch",
    "VPush": "VPush",
    "PandaUPush": "UPush",
    "Scoop": "Scoop",
}


@dataclass(frozen=True)
class PaperVariant:
    """A policy variant of Figs. 5–6.

    Attributes:
        name: Directory name in the results tree.
        rob: w_rob > 0 (robustness term in the RL reward).
        pert: σ_ε > 0 (disturbance during training).
        label: Legend text.
    """

    name: str
    rob: bool
    pert: bool
    label: str


#: Fig. 5's four policy variants {w_rob > 0, = 0} x {σ_ε > 0, = 0}.
PAPER_VARIANTS: tuple[PaperVariant, ...] = (
    PaperVariant("rob1-pert1", True, True, "w_rob > 0, σ_ε > 0"),
    PaperVariant("rob0-pert1", False, True, "w_rob = 0, σ_ε > 0"),
    PaperVariant("rob1-pert0", True, False, "w_rob > 0, σ_ε = 0"),
    PaperVariant("rob0-pert0", False, False, "w_rob = 0, σ_ε = 0"),
)

#: σ_ε of training (Fig. 5 caption: {0.5, 0.5, 1.8, 0.1}); the envs' defaults.
PAPER_TRAIN_SIGMA: dict[str, float] = {
    "Catch": 0.5,
    "VPush": 0.5,
    "PandaUPush": 1.8,
    "Scoop": 0.1,
}


@dataclass(frozen=True)
class PaperRow:
    """A row of Table I.

    Attributes:
        name: Directory name in the results tree.
        method: ``"mtbo"``, ``"bo"`` or ``"ga"``.
        w_lt1: True for w < 1 (robustness in S_w, policy ``rob1-pert1``), False for
            w = 1 (success only, policy ``rob0-pert1``).
        beta: The design-score weight β.
        label: Row label as in the paper.
    """

    name: str
    method: str
    w_lt1: bool
    beta: float
    label: str

    @property
    def policy_variant(self) -> str:
        """The Fig. 5 variant whose policy the row's runs use."""
        return "rob1-pert1" if self.w_lt1 else "rob0-pert1"


#: The seven method rows of Table I, in the paper's order.
PAPER_ROWS: tuple[PaperRow, ...] = (
    PaperRow("mtbo_wlt1_b0", "mtbo", True, 0.0, "MTBO, w < 1, β = 0"),
    PaperRow("mtbo_wlt1_b1", "mtbo", True, 1.0, "MTBO, w < 1, β = 1"),
    PaperRow("mtbo_w1_b1", "mtbo", False, 1.0, "MTBO, w = 1, β = 1"),
    PaperRow("bo_wlt1_b1", "bo", True, 1.0, "BO, w < 1, β = 1"),
    PaperRow("bo_w1_b1", "bo", False, 1.0, "BO, w = 1, β = 1"),
    PaperRow("ga_wlt1_b1", "ga", True, 1.0, "GA, w < 1, β = 1"),
    PaperRow("ga_w1_b1", "ga", False, 1.0, "GA, w = 1, β = 1"),
)


@dataclass(frozen=True)
class PaperCell:
    """The paper's Q_s5 and Q_e5 of one row and env: (mean, std) over 5 seeds."""

    q_s5: tuple[float, float]
    q_e5: tuple[float, float]


def _row(*cells: tuple[float, float, float, float]) -> dict[str, PaperCell]:
    return {
        env: PaperCell((a, b), (c, d))
        for env, (a, b, c, d) in zip(PAPER_ENVS, cells, strict=True)
    }


#: Table I of the paper (SPEC §7), per row and env: (Q_s5 mean, std, Q_e5 mean, std).
PAPER_TABLE1: dict[str, dict[str, PaperCell]] = {
    "mtbo_wlt1_b0": _row(
        (0.79, 0.16, 0.89, 0.09),
        (0.81, 0.10, 0.84, 0.06),
        (0.42, 0.12, 0.46, 0.11),
        (0.85, 0.18, 0.88, 0.16),
    ),
    "mtbo_wlt1_b1": _row(
        (0.55, 0.32, 0.91, 0.06),
        (0.82, 0.11, 0.85, 0.03),
        (0.38, 0.15, 0.53, 0.20),
        (0.88, 0.14, 0.93, 0.11),
    ),
    "mtbo_w1_b1": _row(
        (0.27, 0.26, 0.67, 0.17),
        (0.70, 0.15, 0.80, 0.07),
        (0.10, 0.15, 0.23, 0.17),
        (0.66, 0.36, 0.71, 0.36),
    ),
    "bo_wlt1_b1": _row(
        (0.73, 0.21, 0.92, 0.08),
        (0.73, 0.12, 0.83, 0.09),
        (0.43, 0.12, 0.44, 0.11),
        (0.88, 0.12, 0.90, 0.07),
    ),
    "bo_w1_b1": _row(
        (0.26, 0.20, 0.75, 0.13),
        (0.65, 0.15, 0.83, 0.14),
        (0.14, 0.16, 0.22, 0.20),
        (0.76, 0.38, 0.77, 0.39),
    ),
    "ga_wlt1_b1": _row(
        (0.88, 0.10, 0.91, 0.07),
        (0.78, 0.15, 0.79, 0.12),
        (0.52, 0.08, 0.53, 0.15),
        (0.89, 0.09, 0.91, 0.10),
    ),
    "ga_w1_b1": _row(
        (0.61, 0.14, 0.69, 0.11),
        (0.77, 0.14, 0.82, 0.10),
        (0.16, 0.19, 0.26, 0.21),
        (0.75, 0.38, 0.73, 0.38),
    ),
}

#: Seeds behind each of the paper's Table I cells (the mean ± std it prints).
PAPER_SEEDS = 5

#: N̄_roll of the paper, one per method ("the minimum average number of control policy
#: rollouts to achieve convergence"); the paper does not define it further and the
#: reference never computed it (reference-notes §11).
PAPER_N_ROLL: dict[str, int] = {"mtbo": 650, "bo": 690, "ga": 1140}
