"""The protocol's one home: :mod:`rds_gym.protocol` on the ground floor, read by agents, bench and
experiments; :mod:`rds_gym.bench.protocol` is its face plus the information checks."""

from __future__ import annotations

import ast
from pathlib import Path

import rds_gym.bench.protocol as bench_protocol
import rds_gym.protocol as protocol
from rds_gym.agents import search

GROUND = {"rds_gym.metrics", "rds_gym.validation", "rds_gym.data", "rds_gym.data.lasa"}
"""What the ground-floor protocol may import of rds-gym: the data and the metrics (and what they stand on)."""


def _rds_imports(path: Path) -> set[str]:
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("rds_gym"):
            found |= {node.module} if node.module != "rds_gym" else {f"rds_gym.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("rds_gym")}
    return found


def test_the_protocol_imports_nothing_above_the_data_and_the_metrics() -> None:
    imports = _rds_imports(Path(protocol.__file__))
    assert imports and imports <= GROUND, imports - GROUND


def test_the_bench_face_re_exports_the_same_objects() -> None:
    for name in protocol.__all__:
        assert getattr(bench_protocol, name) is getattr(protocol, name), name
        assert name in bench_protocol.__all__, name
    own = set(bench_protocol.__all__) - set(protocol.__all__)
    assert own == {"InformationError", "check_information", "track_observation_kwargs"}


def test_each_track_has_its_own_named_test_shapes_and_tuning_is_disjoint_from_both() -> None:
    offsets, skill, tuning = protocol.TEST_SHAPES, protocol.SKILL_TEST_SHAPES, protocol.TUNING_SHAPES
    assert len(offsets) == 4 and len(skill) == 8 and set(offsets) < set(skill)
    assert protocol.FULL_PROTOCOL.offset_shapes == offsets
    assert protocol.SKILL_PROTOCOL.offset_shapes == skill == protocol.NEWDEMO_PROTOCOL.offset_shapes
    assert set(tuning).isdisjoint(offsets) and set(tuning).isdisjoint(skill)
    # the search reads them, it keeps no copy
    assert search.TUNING_SHAPES is tuning
    assert set(search.REFUSED_SHAPES) == set(offsets) | set(skill)
    for name in ("TEST_SHAPES", "SKILL_TEST_SHAPES", "TUNING_SHAPES"):
        assert name not in {
            t.id
            for node in ast.walk(ast.parse(Path(search.__file__).read_text()))
            if isinstance(node, (ast.Assign, ast.AnnAssign))
            for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
            if isinstance(t, ast.Name)
        }, f"search.py assigns its own {name}"


def test_the_training_demonstrations_have_one_home() -> None:
    from rds_gym.agents import episodes
    from rds_gym.bench import evaluate

    assert protocol.TRAIN_DEMOS == (0, 1, 2)
    assert episodes.TRAIN_DEMOS is evaluate.TRAIN_DEMOS is protocol.TRAIN_DEMOS
