"""A thin wrapper around one PyBullet physics client.

Every :class:`Sim` owns its own physics server (``DIRECT`` by default, ``GUI`` on request), so several
environments can live in one process without sharing state. PyBullet functions are reached as
attributes, with ``physicsClientId`` filled in (as ``pybullet_utils.bullet_client`` does), and the bound
functions are cached so the per-step cost is one attribute lookup.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import os
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np
import pybullet_data  # type: ignore[import-untyped]

_log = logging.getLogger(__name__)


def bullet() -> Any:
    """The ``pybullet`` module, imported on first use: importing the environments (and building a task
    or its TaskSpec, :func:`rds_gym.envs.task_spec`) needs no PyBullet; a simulation does."""
    import pybullet  # type: ignore[import-not-found]

    return pybullet


DEFAULT_TIMESTEP = 1.0 / 240.0
"""Physics period in seconds (PyBullet's default, 240 Hz)."""


def display_available() -> bool:
    """Whether a PyBullet GUI can open: on Linux it needs an X display (``$DISPLAY``)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY"))
    return True


class Sim:
    """One PyBullet physics client with a fixed physics period and a number of sub-steps per control step.

    Parameters
    ----------
    gui : open the PyBullet GUI instead of a headless ``DIRECT`` server. Without a display (Linux with
        no ``$DISPLAY``) PyBullet's GUI would terminate the process, so the simulation falls back to
        ``DIRECT`` and logs a warning; :attr:`gui` tells which one is running.
    timestep : physics period in seconds.
    n_substeps : physics steps per call of :meth:`step`.
    gravity : gravity vector in m/s².
    """

    def __init__(
        self,
        gui: bool = False,
        timestep: float = DEFAULT_TIMESTEP,
        n_substeps: int = 6,
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
    ) -> None:
        if not (np.isfinite(timestep) and timestep > 0):
            raise ValueError(f"timestep must be a positive number of seconds, got {timestep}")
        if int(n_substeps) != n_substeps or n_substeps < 1:
            raise ValueError(f"n_substeps must be a positive integer, got {n_substeps}")
        if gui and not display_available():
            _log.warning("render_mode='human' needs a display ($DISPLAY is not set): running headless")
            gui = False
        self.gui = bool(gui)
        self.timestep = float(timestep)
        self.n_substeps = int(n_substeps)
        self._cache: dict[str, Any] = {}
        pybullet = bullet()
        self._client = pybullet.connect(pybullet.GUI if self.gui else pybullet.DIRECT)
        if self._client < 0:
            raise RuntimeError("could not start a PyBullet physics server")
        self._pid = os.getpid()
        self.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.setTimeStep(self.timestep)
        self.setGravity(*map(float, gravity))
        # Pair order independent of memory layout: same inputs, same contacts, same result.
        self.setPhysicsEngineParameter(deterministicOverlappingPairs=1)
        if self.gui:
            self.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)
        self._step_fn = functools.partial(pybullet.stepSimulation, physicsClientId=self._client)

    @property
    def client_id(self) -> int:
        """The PyBullet ``physicsClientId`` of this simulation (``-1`` once closed)."""
        return self._client

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._client < 0

    @property
    def dt(self) -> float:
        """Simulated time of one :meth:`step`: ``timestep * n_substeps``."""
        return self.timestep * self.n_substeps

    def __getattr__(self, name: str) -> Any:
        # Only called for names that are not attributes yet: look the function up in pybullet once.
        if name.startswith("_"):
            raise AttributeError(name)
        if self._client < 0:
            raise RuntimeError(f"Sim is closed: cannot call {name}")
        attr = getattr(bullet(), name)
        if callable(attr):
            attr = functools.partial(attr, physicsClientId=self._client)
            self._cache[name] = attr
            object.__setattr__(self, name, attr)
        return attr

    def __dir__(self) -> list[str]:
        # What __getattr__ serves too: pybullet's public functions, bound to this client.
        return sorted({*super().__dir__(), *(n for n in dir(bullet()) if not n.startswith("_"))})

    def step(self) -> None:
        """Advance the physics by :attr:`n_substeps` periods; a closed simulation raises ``RuntimeError``."""
        if self._client < 0:  # the id may belong to a newer client by now
            raise RuntimeError("Sim is closed: cannot step")
        step = self._step_fn
        for _ in range(self.n_substeps):
            step()

    def load_urdf(
        self,
        file_name: str,
        base_position: Sequence[float] = (0.0, 0.0, 0.0),
        base_orientation: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
        fixed_base: bool = True,
        flags: int = 0,
    ) -> int:
        """Load a URDF (paths relative to ``pybullet_data`` work) and return its body id."""
        return self.loadURDF(
            file_name,
            basePosition=list(base_position),
            baseOrientation=list(base_orientation),
            useFixedBase=fixed_base,
            flags=flags,
        )

    def add_visual_box(
        self, half_extents: Sequence[float], position: Sequence[float], rgba: Sequence[float]
    ) -> int:
        """A box that is only drawn: no collision shape, no mass, no cost in the physics step."""
        visual = self.createVisualShape(
            bullet().GEOM_BOX, halfExtents=list(half_extents), rgbaColor=list(rgba)
        )
        return self.createMultiBody(baseMass=0.0, baseVisualShapeIndex=visual, basePosition=list(position))

    def camera_image(
        self, width: int, height: int, view_matrix: Sequence[float], projection_matrix: Sequence[float]
    ) -> np.ndarray:
        """An ``(height, width, 3)`` uint8 RGB image from the headless TinyRenderer."""
        _, _, rgba, _, _ = self.getCameraImage(
            width,
            height,
            viewMatrix=view_matrix,
            projectionMatrix=projection_matrix,
            renderer=bullet().ER_TINY_RENDERER,
            flags=bullet().ER_NO_SEGMENTATION_MASK,
        )
        img = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)
        return np.ascontiguousarray(img[:, :, :3])

    def close(self) -> None:
        """Disconnect; calling it again is a no-op."""
        client, self._client = self._client, -1
        # Drop every function bound to the id: PyBullet hands the same id to the next client it starts.
        for name in self._cache:
            self.__dict__.pop(name, None)
        self._cache.clear()
        if client >= 0 and self._pid == os.getpid():
            pybullet = bullet()
            with contextlib.suppress(pybullet.error):  # server already gone
                pybullet.disconnect(physicsClientId=client)

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # interpreter shutdown: pybullet may be torn down
            self.close()
