"""Paper Table I's rows: the paper's numbers, the GP regimes and bases, and the rows of ``accuracy.md``.

What each row is (:class:`Row`, :data:`TABLE_ROWS`); :mod:`rds_gym.experiments.accuracy` fits and
scores them, :mod:`rds_gym.experiments.accuracy_report` writes the table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rds_gym import catalogue, validation
from rds_gym.catalogue import AUTHORS_GP, ML_RELATIVE_BOUNDS

# Paper Table I (M_e / Q10 / Q90): SEA in mm², V_rmse in mm/s. The paper has no DMP row.
PAPER_TABLE_I: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "Linear+RDS": ((124, 25, 604), (5.2, 3.4, 9.0)),
    "Linear+LMDS": ((233, 44, 842), (6.6, 3.2, 32.4)),
    "SEDS": ((366, 73, 584), (11.5, 8.2, 30.9)),
    "SEDS+RDS": ((81, 27, 251), (2.0, 1.0, 3.2)),
    "SEDS+LMDS": ((195, 66, 437), (6.2, 2.4, 13.3)),
}

TABLE_METHODS = catalogue.TABLE_I
"""Table I's registry methods in order (:data:`rds_gym.catalogue.TABLE_I`); the last is rds-gym's variant."""

GP_REGIMES: dict[str, dict[str, Any]] = {
    **catalogue.GP_REGIMES,
    # the readings of :mod:`rds_gym.experiments.gp_readings`: the learner is fitted with fixed GPs
    # (cheap), then its GPs are refitted on its own training data by the reading's rule
    "gpml": AUTHORS_GP,
    "gpml, per output": AUTHORS_GP,
    "ml, per output": {"relative_length_bounds": ML_RELATIVE_BOUNDS, "optimize_hyperparameters": False},
}
"""GP hyper-parameter regimes of the RDS / LMDS rows: :data:`rds_gym.catalogue.GP_REGIMES` (bounded,
plain maximum likelihood, the authors' fixed GP) and the readings below."""

REFIT_READINGS = ("gpml", "gpml, per output", "ml, per output")
"""Regimes whose GPs :func:`rds_gym.experiments.gp_fits.refit_gps` refits after the learner's fit."""

BASES = ("registry", "seds", "authors")
SUBSAMPLINGS = ("linspace", "authors")
"""``"linspace"``: the protocol's ``round(linspace(0, 999, 100))``; ``"authors"``: the authors' ``1:10:1000``
(indices 0, 10, ..., 990; their SEDS models were trained on those plus the last point)."""


@dataclass(frozen=True)
class Row:
    """One row of Table I: a registry ``method`` in a GP ``gp`` regime (:data:`GP_REGIMES`) on a ``base``.

    ``base``: ``"registry"`` the method as registered (it fits its own base); ``"seds"`` the shape's
    SEDS fitted once and shared by the rows SEDS, SEDS+RDS and SEDS+LMDS (the same model the
    registry's SEDS+RDS would fit, trained once; saved to ``models/``); ``"authors"`` the authors'
    shipped SEDS model of the shape (:mod:`rds_gym.experiments.authors`; needs
    ``RDS_GYM_AUTHORS_DIR``). With ``"seds"`` / ``"authors"`` the method is ``"SEDS"`` (the base
    alone) or ``"SEDS+RDS"`` / ``"SEDS+LMDS"`` (its reshaper's settings).
    """

    name: str
    method: str
    gp: str = "bounded"
    base: str = "registry"
    subsampling: str = "linspace"

    def __post_init__(self) -> None:
        validation.choice("gp", self.gp, list(GP_REGIMES))
        validation.choice("base", self.base, list(BASES))
        validation.choice("subsampling", self.subsampling, list(SUBSAMPLINGS))
        if self.base != "registry":
            validation.choice("method", self.method, ["SEDS", "SEDS+RDS", "SEDS+LMDS"])


TABLE_ROWS: tuple[Row, ...] = (
    Row("Linear+RDS", "Linear+RDS"),
    Row("Linear+RDS, ML", "Linear+RDS", "ml"),
    Row("Linear+RDS, authors' GP", "Linear+RDS", "authors"),
    Row("Linear+LMDS", "Linear+LMDS"),
    Row("Linear+LMDS, ML", "Linear+LMDS", "ml"),
    Row("Linear+LMDS, authors' GP", "Linear+LMDS", "authors"),
    Row("SEDS", "SEDS", base="seds"),
    Row("SEDS (authors' models)", "SEDS", base="authors"),
    Row("SEDS+RDS", "SEDS+RDS", base="seds"),
    Row("SEDS+RDS, ML", "SEDS+RDS", "ml", base="seds"),
    Row("SEDS+RDS, authors' GP", "SEDS+RDS", "authors", base="seds"),
    Row("authors' SEDS + RDS", "SEDS+RDS", base="authors"),
    Row("authors' SEDS + RDS, ML", "SEDS+RDS", "ml", base="authors"),
    Row("authors' SEDS + RDS, authors' GP", "SEDS+RDS", "authors", base="authors"),
    Row("SEDS+LMDS", "SEDS+LMDS", base="seds"),
    Row("SEDS+LMDS, ML", "SEDS+LMDS", "ml", base="seds"),
    Row("DMP", "DMP"),
    Row("Linear+RDS-gated", "Linear+RDS-gated"),
    Row("Linear+RDS-gated, ML", "Linear+RDS-gated", "ml"),
)
"""The rows of ``accuracy.md``, in order: every RDS / LMDS row in the registry's bounded regime, with
plain maximum likelihood (``, ML``) and with the authors' fixed GP (``, authors' GP``)."""

READING_ROWS: tuple[Row, ...] = (
    Row("Linear+RDS, GPML", "Linear+RDS", "gpml"),
    Row("Linear+RDS, GPML per output", "Linear+RDS", "gpml, per output"),
    Row("Linear+RDS, ML per output", "Linear+RDS", "ml, per output"),
    Row("Linear+LMDS, GPML", "Linear+LMDS", "gpml"),
    Row("SEDS+RDS, GPML", "SEDS+RDS", "gpml", base="seds"),
    Row("SEDS+RDS, GPML per output", "SEDS+RDS", "gpml, per output", base="seds"),
    Row("SEDS+RDS, ML per output", "SEDS+RDS", "ml, per output", base="seds"),
    Row("SEDS+LMDS, GPML", "SEDS+LMDS", "gpml", base="seds"),
    Row("SEDS, 1:10:1000", "SEDS", base="seds", subsampling="authors"),
    Row("SEDS+RDS, 1:10:1000", "SEDS+RDS", base="seds", subsampling="authors"),
    Row("SEDS+RDS, ML, 1:10:1000", "SEDS+RDS", "ml", base="seds", subsampling="authors"),
    Row("SEDS+RDS, ML, 1:10:1000, committed SEDS", "SEDS+RDS", "ml", base="seds", subsampling="authors"),
)
"""The rows of ``gp_readings.md`` (``rds-gym reproduce gp-readings``, not part of ``accuracy.md``): the
GP readings of :mod:`rds_gym.experiments.gp_readings` (rules fixed before scoring), and the authors'
sub-sampling ``1:10:1000`` (``subsampling="authors"``: the SEDS retrained on those samples plus the last,
as the authors' models were; the last row keeps the committed SEDS, see
:data:`rds_gym.experiments.gp_readings.ON_COMMITTED_SEDS`)."""

_ROWS_BY_NAME = {r.name: r for r in TABLE_ROWS + READING_ROWS}


def table_row(name: str) -> Row | None:
    """The row of :data:`TABLE_ROWS` or :data:`READING_ROWS` called ``name``; ``None`` if there is none."""
    return _ROWS_BY_NAME.get(name)


def row_spec(name: str | Row) -> Row:
    """The :class:`Row` called ``name`` (a row of :data:`TABLE_ROWS`, or any registry method as is)."""
    if isinstance(name, Row):
        return name
    row = table_row(name)
    if row is not None:
        return row
    if name not in catalogue.method_names():
        raise ValueError(f"{name!r} is neither a Table I row ({list(_ROWS_BY_NAME)}) nor a registered method")
    return Row(name, name)


TIME_INDEXED = ("DMP",)
"""Methods without a velocity field (their command depends on their own time, not only on ``x``):
their ``V_rmse`` is taken along their own reproduction from the demonstration's start, at its time
stamps (see :func:`~rds_gym.experiments.accuracy.trajectory_velocities`)."""
