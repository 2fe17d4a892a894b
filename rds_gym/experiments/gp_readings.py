"""Table I's GP under two more readings of the paper's "the optimal hyper-parameters are learned from
the given demonstrations by maximizing the marginal log-likelihood [Rasmussen06]" (Sec. V-A), and the
authors' sub-sampling ``1:10:1000``: ``rds-gym reproduce gp-readings`` -> ``gp_readings.{csv,md}``.

What the authors' public MATLAB (``matteosaveriano/RDS``) fixes, file by file:

* ``main_LASA.m``: ``GPR(1).logtheta = [log(2.); log(sqrt(1.0)); log(sqrt(.3))]`` and
  ``GPR(1).covfunc = {'covSum', {'covSEiso','covNoise'}}`` (GPML's covariance specification), copied to
  ``GPR(2)`` and ``GPR(3)``: one GP struct per output, each with its own ``logtheta``; sub-sampling
  ``sInd = 1:samplingRate:demoSize`` with ``samplingRate = 10`` (``1:10:1000``).
* ``Lib/GPR_Matteo/squaredExponentialCov.m``: reads ``lenScale = exp(logtheta(1))`` and divides the
  squared distance by ``2*lenScale`` -- so in the authors' own kernel ``l = 2 mm²`` (the ``authors``
  regime of Table I), whereas GPML's ``covSEiso`` reads ``logtheta(1)`` as ``log ell`` (``l = ell² = 4``).
* ``Lib/DS_Handles/GPR_Matteo/trainGP.m``: "assuming all the GPR with same hyperparameters" (one
  covariance matrix for every output); ``MD_GP_Regression.m`` likewise.
* No file calls GPML's ``gpr`` or ``minimize``: the public code never optimises the hyper-parameters.

So the ML step of the paper is not in the released code; the rules below are what GPML itself
(Rasmussen & Williams' toolbox that ``[Rasmussen06]`` and the ``covfunc`` above point to) does by
default. They were fixed here, and written down, before any of them was scored:

* ``gpml`` -- GPML's optimiser :func:`~rds_gym.experiments.gp_fits.minimize`, a port of Rasmussen's
  conjugate-gradient ``minimize.m`` (Polak-Ribiere directions, a line search by quadratic/cubic interpolation
  and extrapolation under the Wolfe-Powell conditions; its constants INT = 0.1, EXT = 3, MAX = 20, RATIO = 10,
  SIG = 0.1, RHO = SIG/2), called as GPML's documentation and demos call it, ``minimize(loghyper, 'gpr', -100,
  covfunc, x, y)``: at most 100 function evaluations (:data:`~rds_gym.experiments.gp_fits.GPML_LENGTH`) of the
  negative log marginal likelihood, in GPML's parametrisation of ``covSum{covSEiso, covNoise}``, ``phi = [log
  ell, log sigma_f, log sigma_n]`` (kernel ``sigma_f² exp(-|d|²/(2 ell²)) + sigma_n² delta``), from the
  authors' ``logtheta`` read as GPML reads it (:data:`~rds_gym.experiments.gp_fits.GPML_START`: ``ell = 2
  mm``, i.e. ``l = 4 mm²``; ``sigma_f² = 1``; ``sigma_n² = 0.3``), no bounds (GPML has none). The outputs
  share one set of hyper-parameters (their likelihoods summed, as the ``ML`` rows do, and as ``trainGP.m``
  assumes).
* ``gpml, per output`` -- the same, but one GP per output, each minimised on its own output from
  the same start (the authors' one struct per output, each with its own ``logtheta``).
* ``ml, per output`` -- the ``ML`` rows' optimiser (L-BFGS-B with restarts in the ``ML`` rows' wide
  bounds), one GP per output, each on its own output.

For LMDS the two GPs (rotation angle, log speed) have one output each in 2-D, so "per output" is what its
``ML`` rows already are; only ``gpml`` is new there. A learner is fitted as in every other Table I row
(:mod:`rds_gym.experiments.accuracy`), then its GPs are refitted on its own training data by the reading's
rule (:func:`~rds_gym.experiments.gp_fits.refit_gps`, in :mod:`rds_gym.experiments.gp_fits` with the rest of
the fitting); nothing else of the learner changes. The SEDS bases are the committed models
(``results/paper/models/seds``), not retrained.

The verdict rule, also fixed before scoring: a reading brings Table I's velocity error to the paper if
the median training ``V_rmse`` of its Linear+RDS and SEDS+RDS rows is within 10 % of the paper's 5.2
and 2.0 mm/s; it brings the LMDS rows to the paper if the median SEA and ``V_rmse`` of its Linear+LMDS
and SEDS+LMDS rows are within 10 % of the paper's 233 mm² / 6.6 mm/s and 195 mm² / 6.2 mm/s.

The authors' sub-sampling (the rows ``..., 1:10:1000``; the protocol's ``subsampling="authors"``):
indices 0, 10, ..., 990 of each 1000-sample demonstration plus the last sample (the goal) form the
reference; the training set is those 100 without their last 10 (90 points, 0-890); the SEDS base is
retrained on the 101-sample references, as the authors' shipped models were, once per shape, and saved
to ``models/seds_1to10/`` (loaded from there when present).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import metrics, persistence
from rds_gym.data import lasa
from rds_gym.experiments import retrain_report
from rds_gym.experiments.gp_fits import gp_summary
from rds_gym.experiments.table_i import TABLE_ROWS

COMMAND = "rds-gym reproduce gp-readings"
RETRAIN_COMMAND = "OPENBLAS_CORETYPE=<kernel> rds-gym reproduce retrain --tables readings"
DEFAULT_MODELS = Path("results/paper/models")
"""The committed SEDS models the rows on the protocol's sub-sampling are scored on (not retrained)."""
REFERENCE_ROWS = tuple(r.name for r in TABLE_ROWS)
"""``accuracy.csv``'s rows shown beside the readings (every Table I row: the same protocol and committed
SEDS models), each with its re-train band."""
ON_COMMITTED_SEDS = ("SEDS+RDS, ML, 1:10:1000, committed SEDS",)
"""Rows on the authors' sub-sampling whose SEDS is the committed one (trained on the protocol's
sub-sampling), not retrained: what the authors' indices alone change."""
TOLERANCE = 0.10
"""The verdict's band around the paper's medians (fixed before scoring)."""
VERDICTS = (
    ("GPML", ("Linear+RDS, GPML", "SEDS+RDS, GPML"), ("Linear+LMDS, GPML", "SEDS+LMDS, GPML")),
    # LMDS: one output per GP in 2-D, so its per-output readings are its GPML / ML rows
    ("GPML per output", ("Linear+RDS, GPML per output", "SEDS+RDS, GPML per output"), ()),
    (
        "ML per output",
        ("Linear+RDS, ML per output", "SEDS+RDS, ML per output"),
        ("Linear+LMDS, ML", "SEDS+LMDS, ML"),
    ),
)
"""Per reading: its RDS rows (``V_rmse`` checked) and its LMDS rows (SEA and ``V_rmse`` checked)."""


def authors_seds(shape: str, models: Path, out: Path) -> Any:
    """The shape's SEDS trained on the authors' sub-sampling (the 101-sample references): loaded from
    ``models/seds_1to10`` or ``out/models/seds_1to10`` when there, else trained and saved to the latter."""
    from dataclasses import replace

    from rds_gym.ds.seds import SEDS
    from rds_gym.experiments import accuracy
    from rds_gym.experiments.io import blas_kernel

    for root in (Path(models), Path(out) / "models"):
        path = accuracy.seds_model_path(root, shape, "authors")
        if path.is_file():
            return persistence.load(path, SEDS)
    protocol = replace(accuracy.PROTOCOL, subsampling="authors")
    seds = accuracy.fit_seds(shape, accuracy.reference_demos(shape, protocol))
    path.parent.mkdir(parents=True, exist_ok=True)
    persistence.save(seds, path, metadata={"shape": shape, "command": COMMAND,
                                           "protocol": accuracy.protocol_summary(protocol),
                                           "blas_kernel": blas_kernel()})  # fmt: skip
    return seds


def shape_job(args: tuple[str, tuple[Any, ...], Path | None, Path]) -> list[dict]:
    """Every row of ``rows`` on one shape (its SEDS bases loaded, or for ``1:10:1000`` trained once).
    ``models`` ``None``: a re-train (:mod:`rds_gym.experiments.retrain`): every SEDS base is trained
    here, on either sub-sampling, and none is saved."""
    from dataclasses import replace

    from rds_gym.ds.seds import SEDS
    from rds_gym.experiments import accuracy

    shape, rows, models, out = args
    bases: dict[str, Any] = {}
    result = []
    for row in rows:
        base = None
        if row.base == "seds":
            which = "linspace" if row.name in ON_COMMITTED_SEDS else row.subsampling
            if which not in bases:
                if models is None and which == "authors":
                    refs = accuracy.reference_demos(shape, replace(accuracy.PROTOCOL, subsampling="authors"))
                    bases["authors"] = accuracy.fit_seds(shape, refs)
                elif models is None:
                    bases["linspace"] = accuracy.fit_seds(shape, accuracy.training_demos(shape))
                elif which == "authors":
                    bases["authors"] = authors_seds(shape, models, out)
                else:
                    bases["linspace"] = persistence.load(accuracy.seds_model_path(models, shape), SEDS)
            base = bases[which]
        res = accuracy.reproduce_shape(shape, row, keep_model=True, base=base, record_unintegrable=True)
        hp = gp_summary(res.model)
        for r in res.rows:
            r["gp_hyperparameters"] = hp
            r.setdefault("note", "")
        result += res.rows
    return result


def _csv_rows(path: Path) -> list[dict]:
    import csv

    def num(v: str) -> Any:
        try:
            return float(v)
        except ValueError:
            return v

    with open(path, newline="") as fh:
        return [{k: num(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def run(
    out: Path,
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    figures: bool = True,
    models: Path | None = None,
    workers: int | None = None,
) -> list[dict]:
    """Score :data:`~rds_gym.experiments.table_i.READING_ROWS` on ``shapes``: ``gp_readings.csv`` and
    ``gp_readings.md`` in ``out``. ``models``: the committed SEDS models (default
    :data:`DEFAULT_MODELS`); no SEDS on the protocol's sub-sampling is retrained. (``figures``: none.)"""
    from rds_gym.experiments.io import write_csv, write_markdown
    from rds_gym.experiments.parallel import parallel_map
    from rds_gym.experiments.table_i import READING_ROWS

    out = Path(out)
    models = DEFAULT_MODELS if models is None else Path(models)
    from rds_gym.experiments import accuracy

    absent = [s for s in shapes if not accuracy.seds_model_path(models, s).is_file()]
    if absent:
        raise FileNotFoundError(f"no committed SEDS model for {absent} under {models / 'seds'}")
    t0 = time.perf_counter()
    per_shape = parallel_map(shape_job, [(s, READING_ROWS, models, out) for s in shapes], workers=workers,
                             label="gp-readings")  # fmt: skip
    elapsed = time.perf_counter() - t0
    order = {r.name: i for i, r in enumerate(READING_ROWS)}
    rows = sorted(
        (r for rs in per_shape for r in rs), key=lambda r: (order[r["method"]], shapes.index(r["shape"]))
    )
    write_csv(rows, out / "gp_readings.csv")
    reference = out / "accuracy.csv"
    ref_rows = _csv_rows(reference) if reference.is_file() else []
    ref_rows = [r for r in ref_rows if r["shape"] in shapes]
    from rds_gym.experiments.parallel import wall_time

    text = report(
        rows, ref_rows, shapes, wall_time(elapsed, workers), models, retrain_report.median_bands(out)
    )
    write_markdown(
        text, out / "gp_readings.md", COMMAND + ("" if models == DEFAULT_MODELS else f" --models {models}")
    )
    if any((out / "retrain" / "readings").glob("*.csv")):  # retrain.md compares them with this run
        write_markdown(retrain_report.summary_markdown(out), out / "retrain.md", retrain_report.COMMAND)
    return rows


def rewrite_report(out: Path) -> Path:
    """Re-render ``gp_readings.md`` from the committed ``gp_readings.csv`` (and ``accuracy.csv``) with the
    re-train bands found now (:func:`rds_gym.experiments.retrain_report.median_bands`); the run's cost line is
    kept from the existing report. Called by ``rds-gym reproduce retrain --tables readings``."""
    import re

    from rds_gym.experiments.io import write_markdown

    out = Path(out)
    path = out / "gp_readings.csv"
    if not path.is_file():
        raise FileNotFoundError(f"no {path}: run `{COMMAND}` first")
    rows = _csv_rows(path)
    present = {str(r["shape"]) for r in rows}
    shapes = tuple(s for s in lasa.SINGLE_NAMES if s in present)
    md = out / "gp_readings.md"
    found = re.search(r"wall time [^.]*", md.read_text()) if md.is_file() else None
    cost = found.group(0) if found else "wall time of the scoring run not recorded"
    reference = out / "accuracy.csv"
    ref_rows = [r for r in _csv_rows(reference) if r["shape"] in present] if reference.is_file() else []
    text = report(rows, ref_rows, shapes, cost, DEFAULT_MODELS, retrain_report.median_bands(out))
    command = f"{COMMAND}`; bands re-read by `{RETRAIN_COMMAND}"
    return write_markdown(text, md, command)


def _stats(rows: list[dict], name: str) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    sel = [r for r in rows if r["method"] == name]
    return metrics.summary([float(r["sea_mm2"]) for r in sel]), metrics.summary(
        [float(r["vrmse_mm_s"]) for r in sel]
    )


def _ratio(value: float, paper: float) -> str:
    rel = value / paper - 1
    return f"{100 * rel:+.0f} %" + (" ✓" if abs(rel) <= TOLERANCE else "")


def _median_hp(rows: list[dict], name: str) -> str:
    """Median over shapes of each GP's l / sigma_f² / sigma_n² (and GPML evaluations)."""
    per: dict[str, dict[str, list[float]]] = {}
    for r in rows:
        if r["method"] != name or int(float(r["demo"])) != 0 or not r.get("gp_hyperparameters"):
            continue
        for item in str(r["gp_hyperparameters"]).split():
            gp, *kv = item.split(":")
            for k, v in (x.split("=") for x in kv):
                per.setdefault(gp, {}).setdefault(k, []).append(float(v))
    return "; ".join(
        f"{gp}: " + ", ".join(f"{k} {np.median(v):.3g}" for k, v in d.items()) for gp, d in per.items()
    )


def _unintegrable(rows: list[dict], name: str) -> str:
    sel = [r for r in rows if r["method"] == name]
    n = sum(str(r.get("note", "")).startswith("not integrable") for r in sel)
    return f"{n} / {len(sel)}"


def _band(bands: dict[str, dict[str, tuple[float, float, int]]], name: str) -> str:
    b = bands.get(name)
    if b is None or b["sea_mm2"][2] < 2:
        return "not re-trained"
    (s_lo, s_hi, n), (v_lo, v_hi, _) = b["sea_mm2"], b["vrmse_mm_s"]
    return f"{s_lo:.0f}–{s_hi:.0f}; {v_lo:.2f}–{v_hi:.2f} ({n} runs)"


def report(
    rows: list[dict],
    ref_rows: list[dict],
    shapes: tuple[str, ...],
    cost: str,
    models: Path,
    bands: dict[str, dict[str, tuple[float, float, int]]] | None = None,
) -> str:
    """``gp_readings.md`` from the rows :func:`run` measured (and ``accuracy.csv``'s reference rows);
    ``bands``: each row's re-train band of medians
    (:func:`rds_gym.experiments.retrain_report.median_bands`)."""
    bands = {} if bands is None else bands
    from rds_gym.experiments.io import markdown_table
    from rds_gym.experiments.table_i import PAPER_TABLE_I, READING_ROWS, row_spec

    def fmt(t: tuple[float, float, float], digits: str) -> str:
        return " / ".join(format(v, digits) for v in t)

    table = []
    medians: dict[str, tuple[float, float]] = {}
    sources = [
        (n, ref_rows, "accuracy.csv") for n in REFERENCE_ROWS if any(r["method"] == n for r in ref_rows)
    ]
    sources += [(r.name, rows, "this run") for r in READING_ROWS if any(x["method"] == r.name for x in rows)]
    for name, src, where in sources:
        spec = row_spec(name)
        sea, vr = _stats(src, name)
        medians[name] = (sea[0], vr[0])
        paper = PAPER_TABLE_I.get(spec.method)
        table.append([
            name, where, fmt(sea, ".0f"), fmt(vr, ".2f"),
            "–" if paper is None else " / ".join(f"{v:g}" for v in paper[0]),
            "–" if paper is None else " / ".join(f"{v:g}" for v in paper[1]),
            "–" if paper is None else _ratio(sea[0], paper[0][0]),
            "–" if paper is None else _ratio(vr[0], paper[1][0]),
            _band(bands, name),
            _unintegrable(src, name),
            _median_hp(src, name) if where == "this run" else "",
        ])  # fmt: skip
    lines = [
        "# Table I under other readings of the paper's GP, and the authors' sub-sampling",
        "",
        f"{len(shapes)} LASA shapes, 3 reproductions each (the accuracy protocol of `accuracy.md`); "
        f"SEDS bases on the protocol's sub-sampling: the committed models `{models}/seds` (not retrained). "
        f"{cost}.",
        "",
        markdown_table(
            [
                "row",
                "source",
                "SEA [mm²] Me / Q10 / Q90",
                "V_rmse [mm/s] Me / Q10 / Q90",
                "paper SEA",
                "paper V_rmse",
                "median SEA vs paper",
                "median V_rmse vs paper",
                "re-train band (median SEA [mm²]; median V_rmse [mm/s])",
                "not integrable ²",
                "GP hyper-parameters (median over shapes; l in mm², evals = GPML function evaluations)",
            ],
            table,
        ),  # fmt: skip
        "",
        "✓: within 10 % of the paper's median. SEA: full rollout against the 100-sample demonstration "
        "(101 with 1:10:1000); V_rmse: the field on the training points. Re-train band: the lowest and "
        "highest median over the committed run and every re-train or re-score under another OpenBLAS "
        "kernel found in `retrain/` (`OPENBLAS_CORETYPE=<kernel> rds-gym reproduce retrain`; this table's "
        "own rows: `--tables readings`; per run in `retrain.md`). ² Reproductions RK4 could not integrate "
        "even at the protocol's finest divided step (the fitted field too stiff: a GP with a tiny length "
        "and a large signal variance): recorded with SEA = ∞ (worse than any, so they count in the "
        "medians and quantiles), their field's V_rmse scored as every other (rule stated after the "
        "first full run stopped on one; `accuracy.reproduce_shape(record_unintegrable=True)`).",
        "",
        "**Readings** (rules fixed before scoring; `rds_gym/experiments/gp_readings.py`): `GPML` = GPML's "
        "`minimize` (conjugate gradients, at most 100 function evaluations, `-100`) from the authors' "
        "`logtheta = [log 2; log 1; log √0.3]` read as GPML reads it (ℓ = 2 mm, l = 4 mm², σ_f² = 1, "
        "σ_n² = 0.3), no bounds, outputs sharing one set; `GPML per output` = the same, one GP per output; "
        "`ML per output` = the `ML` rows' L-BFGS-B with restarts, one GP per output. LMDS's GPs have one "
        "output each in 2-D, so only `GPML` is new there. `1:10:1000`: the authors' sub-sampling "
        "(indices 0, 10, …, 990 plus the last sample as the reference, the first 90 for training), the "
        "SEDS retrained on the 101-sample references as the authors' models were (`models/seds_1to10`).",
        "",
        "**Verdict** (rule fixed before scoring: the medians within 10 % of the paper's).",
    ]
    for label, rds_rows, lmds_rows in VERDICTS:
        for what, names in (("the RDS rows' V_rmse", rds_rows), ("the LMDS rows", lmds_rows)):
            if not names or not all(n in medians for n in names):
                continue
            checks, ok = [], True
            for n in names:
                paper = PAPER_TABLE_I[row_spec(n).method]
                m_sea, m_vr = medians[n]
                keys = [("V_rmse", m_vr, paper[1][0])]
                if "LMDS" in n:
                    keys.insert(0, ("SEA", m_sea, paper[0][0]))
                for key, v, p in keys:
                    inside = abs(v / p - 1) <= TOLERANCE
                    ok &= inside
                    checks.append(f"{n} {key} {v:.3g} vs {p:g} ({'within' if inside else 'outside'} 10 %)")
            lines.append(
                f"- {label}: {'brings' if ok else 'does not bring'} {what} to the paper: "
                + "; ".join(checks)
                + "."
            )
    for n in [r.name for r in READING_ROWS if r.subsampling == "authors"]:
        if n in medians:
            paper = PAPER_TABLE_I[row_spec(n).method]
            lines.append(f"- {n}: median SEA {medians[n][0]:.3g} mm² (paper {paper[0][0]:g}, "
                         f"{_ratio(medians[n][0], paper[0][0])}), V_rmse {medians[n][1]:.3g} mm/s "
                         f"(paper {paper[1][0]:g}, {_ratio(medians[n][1], paper[1][0])}).")  # fmt: skip
    return "\n".join(lines) + "\n"
