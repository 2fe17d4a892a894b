"""The bench's face of the comparison protocol, and the checks of what an agent may observe.

The protocol itself (shapes, training demonstrations, starts, stall constants, tracks, intervals) has
one home, :mod:`rds_gym.protocol`, on the ground floor so that the agents and the experiments read it
too; everything of it is re-exported here under the same names (the same objects). What lives here is
what needs the environments: :func:`track_observation_kwargs` and :func:`check_information`, which
refuse an agent observing what its track forbids (:class:`InformationError`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rds_gym.protocol import (
    DS_SHAPES,
    FULL_PROTOCOL,
    N_BOOTSTRAP,
    N_DRAWS,
    N_VALIDATION_DRAWS,
    NEWDEMO_PROTOCOL,
    OFFSETS_MM,
    PROTOCOLS,
    QUICK_NEWDEMO_PROTOCOL,
    QUICK_PROTOCOL,
    QUICK_SKILL_PROTOCOL,
    SKILL_PROTOCOL,
    SKILL_TEST_SHAPES,
    STALL_RADIUS_FACTOR,
    STALL_SECONDS,
    STALL_SPEED_FRACTION,
    TEST_SHAPES,
    TRACKS,
    TRAIN_DEMOS,
    TUNING_SHAPES,
    TURNING_ANGLES_DEG,
    VALIDATION_OFFSETS_MM,
    Protocol,
    bootstrap_ci,
    bootstrap_ratio_ci,
    offset_starts,
    skill_test_shapes,
    turning_angle,
    validation_starts,
)

__all__ = [
    "DS_SHAPES",
    "FULL_PROTOCOL",
    "N_BOOTSTRAP",
    "N_DRAWS",
    "N_VALIDATION_DRAWS",
    "NEWDEMO_PROTOCOL",
    "OFFSETS_MM",
    "PROTOCOLS",
    "QUICK_NEWDEMO_PROTOCOL",
    "QUICK_PROTOCOL",
    "QUICK_SKILL_PROTOCOL",
    "SKILL_PROTOCOL",
    "SKILL_TEST_SHAPES",
    "STALL_RADIUS_FACTOR",
    "STALL_SECONDS",
    "STALL_SPEED_FRACTION",
    "TEST_SHAPES",
    "TRACKS",
    "TRAIN_DEMOS",
    "TUNING_SHAPES",
    "TURNING_ANGLES_DEG",
    "VALIDATION_OFFSETS_MM",
    "InformationError",
    "Protocol",
    "bootstrap_ci",
    "bootstrap_ratio_ci",
    "check_information",
    "offset_starts",
    "skill_test_shapes",
    "track_observation_kwargs",
    "turning_angle",
    "validation_starts",
]


class InformationError(ValueError):
    """An agent observes what its track forbids (the scored demonstration in the skill track)."""


def track_observation_kwargs(agent: Any, track: str | None) -> dict[str, Any]:
    """The observation arguments of ``agent``'s evaluation environments on ``track``: its own
    (:func:`rds_gym.envs.agent_observation_kwargs`) and, on the ``"newdemo"`` track, for an agent
    whose observation holds reference points, ``reference_source="scored"``: the demonstration handed
    over is the reference it observes (zero-shot). Other agents' observations are left as they are."""
    from rds_gym.envs import agent_observation_kwargs

    kwargs = agent_observation_kwargs(agent)
    if track is not None and track not in TRACKS:
        raise ValueError(f"unknown information track {track!r}; the tracks are {', '.join(TRACKS)}")
    if track == "newdemo" and kwargs.get("reference_offsets"):
        kwargs["reference_source"] = "scored"
    return kwargs


def check_information(agent: Any, track: str | None, train_demos: Sequence[int]) -> tuple[str, ...]:
    """What ``agent`` observes on ``track`` (:func:`rds_gym.envs.observed_information` of
    :func:`track_observation_kwargs`); :class:`InformationError` if ``track`` forbids it. Only the
    skill track forbids anything (the scored demonstration); an agent whose ``bench_role`` is
    ``"ceiling"`` (the scripted tracker) is a reference point, not a contender, and is let through.
    The new-demonstration track hands that demonstration to every agent, so observing it is allowed."""
    kwargs = track_observation_kwargs(agent, track)
    from rds_gym.envs import observed_information

    seen = observed_information(kwargs, train_demos)
    if track == "skill" and "scored reference" in seen and getattr(agent, "bench_role", None) != "ceiling":
        raise InformationError(
            f"{type(agent).__name__} observes the scored demonstration (its observation arguments "
            f"{kwargs}); the skill track allows only {TRACKS['skill']}"
        )
    return seen
