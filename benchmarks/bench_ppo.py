"""PPO's training throughput: ``bench_learners.py --agents ppo`` (kept for the old command line).

Usage: ``python benchmarks/bench_ppo.py [--settings config|sweep] [--shape ...] [--steps N] [--rounds N]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_learners import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(["--agents", "ppo", *sys.argv[1:]]))
