"""Reference outputs of the environments, recorded before the env core was restructured.

``collect()`` runs a fixed set of seeded episodes through the public API only (``gymnasium.make``,
``reset``, ``step``, ``render``, ``replay_reference``) and returns every number they produce.
``tests/data/envs_golden.npz`` holds what the pre-refactor code (commit cc65638) returned, regenerated
once on purpose when the reward changed (issue 12: episodes succeed only once the reference has
ended, lingering after it costs per second, no truncation penalty). That regeneration left every
observation, path, area and distance identical where both recordings have it (episodes that used to
stop at the first touch of the goal now run on to the reference's end); the rewards from the step the
reference ends, the flags, SEA and the replay results and frames changed.
``tests/test_envs_golden.py`` asserts the current code still returns the same numbers.

Regenerate only on purpose (a deliberate change of the environments' numbers):
``.venv/bin/python -m tests.envs_golden --write`` (``--only joint --only replay_joint`` to replace the
JointReshape arrays alone, as was done once when that task was redesigned: whole motions from seven
starts, the line begun with the motion, a 0.27 rad tolerance).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import rds_gym  # noqa: F401  (registers the environments)
from rds_gym.envs.replay import replay_reference
from rds_gym.envs.tasks import aligned_reference

GOLDEN = Path(__file__).parent / "data" / "envs_golden.npz"
LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"


def _follow(env: gym.Env) -> np.ndarray:
    u = env.unwrapped
    ref = aligned_reference(u.reference, u.control_dt, u.max_steps)
    return (np.diff(ref, axis=0) / u.control_dt / u.max_speed).astype(np.float32)


def _episode(env: gym.Env, actions, seed: int, options: dict | None = None, track: bool = False):
    """Reset, step until the actions run out or the episode ends; every number produced."""
    obs, info0 = env.reset(seed=seed, options=options)
    u = env.unwrapped
    ref = aligned_reference(u.reference, u.control_dt, u.max_steps) if track else None
    observations, rewards, areas, dists, flags = [obs], [], [], [], []
    end: dict = {}
    for k, a in enumerate(actions):
        if track:  # obs-feedback tracking of the reference (the hold test's controller)
            p = observations[-1][:2].astype(float)
            a = ((ref[k + 1] - ref[k]) / u.control_dt + 4.0 * (ref[k] - p)) / u.max_speed
        obs, r, terminated, truncated, info = env.step(a)
        observations.append(obs)
        rewards.append(r)
        areas.append(info["area"])
        dists.append(info["distance_to_goal"])
        flags.append((terminated, truncated, info["is_success"]))
        if terminated or truncated:
            end = info
            break
    out = {
        "obs": np.array(observations),
        "rewards": np.array(rewards, dtype=float),
        "areas": np.array(areas),
        "dists": np.array(dists),
        "flags": np.array(flags, dtype=bool),
        "reset_dist": np.array([info0["distance_to_goal"]]),
    }
    if end:
        out["sea"] = np.array([end["sea"]])
        out["path"] = end["path"]
        out["reference"] = end["reference"]
    return out


def collect() -> dict[str, np.ndarray]:
    """Every recorded number, as a flat ``{case/field: array}`` dict."""
    results: dict[str, dict[str, np.ndarray]] = {}
    rng = np.random.default_rng(0)
    lasa_actions = rng.uniform(-1.5, 1.5, size=(50, 2)).astype(np.float32)
    joint_actions = rng.uniform(-1.5, 1.5, size=(50, 7)).astype(np.float32)

    def run(name: str, env_id: str, actions=None, seed: int = 7, options=None, track=False, **kw) -> None:
        env = gym.make(env_id, **kw)
        try:
            acts = _follow(env) if actions is None else actions
            results[name] = _episode(env, acts, seed, options, track)
        finally:
            env.close()

    run("lasa_random", LASA, lasa_actions, start_noise=3.0)
    run("joint_random", JOINT, joint_actions, start_noise=0.05)
    run("lasa_random_demo5", LASA, lasa_actions, seed=3, options={"demo": 5}, shape="Angle", n_points=100)
    run("lasa_follow_kuka", LASA, shape="NShape", demo=2, robot="kuka_iiwa")
    run("joint_random_kuka", JOINT, joint_actions, robot="kuka_iiwa")
    push = {"kind": "push", "start": 0.5, "duration": 0.2, "velocity": (0.0, -60.0)}
    run("lasa_push", LASA, shape="Sine", demo=0, perturbation=push)
    hold = {"kind": "hold", "start": 0.5, "duration": 0.5}
    run("lasa_hold", LASA, np.zeros((700, 2)), track=True, shape="GShape", demo=0, perturbation=hold)
    jpush = {"kind": "push", "start": 0.3, "duration": 0.2, "velocity": [0.5, -0.5] * 3 + [0.5]}
    run("joint_push", JOINT, perturbation=jpush)
    run("joint_hold", JOINT, perturbation={"kind": "hold", "start": 0.4, "duration": 0.3})
    run("lasa_zero", LASA, np.zeros((700, 2), np.float32), shape="Zshape", demo=1)
    run("joint_zero", JOINT, np.zeros((300, 7), np.float32))

    flat = {f"{case}/{field}": v for case, fields in results.items() for field, v in fields.items()}
    demos = []
    env = gym.make(LASA, shape="Angle", demos=[0, 2, 4], n_points=100, start_noise=2.0)
    try:
        for s in range(10):
            obs, info = env.reset(seed=s)
            demos.append([info["demo"], *obs.tolist()])
    finally:
        env.close()
    flat["lasa_reset_choice"] = np.array(demos)
    for env_id, kw, key in ((LASA, {"shape": "Sshape"}, "replay_sshape"), (JOINT, {}, "replay_joint")):
        env = gym.make(env_id, render_mode="rgb_array", render_size=(120, 100), **kw)
        try:
            res = replay_reference(env, seed=0)
        finally:
            env.close()
        flat[key] = np.array([res.episode_return, res.steps, res.is_success, res.sea, res.distance_to_goal])
        flat[key + "/frame"] = res.frame
    return flat


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help=f"overwrite {GOLDEN}")
    parser.add_argument("--out", type=Path, help="write to this file instead")
    parser.add_argument(
        "--only",
        action="append",
        metavar="PREFIX",
        help="replace only the arrays whose key starts with PREFIX (repeatable); keep the others as recorded",
    )
    args = parser.parse_args()
    out = args.out or (GOLDEN if args.write else None)
    if out is None:
        raise SystemExit("pass --write or --out FILE")
    data = collect()
    if args.only:
        with np.load(GOLDEN) as golden:
            kept = {k: golden[k] for k in golden.files if not k.startswith(tuple(args.only))}
        data = kept | {k: v for k, v in data.items() if k.startswith(tuple(args.only))}
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, **data)
    print(f"{len(data)} arrays written to {out}")


if __name__ == "__main__":
    main()
