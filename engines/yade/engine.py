"""The Stokesian engine: one entry point per YADE step, for any system of ``engines.dynamics``.

:class:`StokesianEngine` is called once per step from a PyRunner placed
between ForceResetter and NewtonIntegrator (:func:`install_engine`).  Each call

1. reads the scene (sphere centres; orientations when the system uses them) and
   lets the system build its state (``system.observe``: the rigid system's state
   is the centres, the flexible one adds orientations and the contact state left
   by the previous step);
2. takes one accepted step with the step controller
   (:func:`engines.dynamics.advance`: colloidal forces, SD mobility solve, error
   control);
3. pushes the colloidal forces (and torques) into ``O.forces`` (for export:
   Newton ignores forces on blocked bodies), sets the units' velocities and
   ``O.dt`` to the accepted step.

YADE's NewtonIntegrator then moves every unit exactly as the system's own
``move`` does (pos += v dt, ori = q(w dt) ori).  The physics is all in the pure
systems; the engine holds only what links one step to the next (the last step
and the proposed next step size).
"""
from __future__ import annotations

import itertools

from yade import O
from yade.wrapper import ForceResetter, NewtonIntegrator, PyRunner

from ..dynamics import Step, advance
from ..dynamics.rk import truncated
from .scene import Scene

__all__ = ["StokesianEngine", "install_engine", "run_installed", "step"]


class StokesianEngine:
    """Per-step engine: colloidal forces + SD mobility -> unit velocities and O.dt.

    scene: the Scene; system: RigidStepper or FlexibleStepper (engines.dynamics).
    locate: optional ``locate(state, step) -> tau | None``, called for steps with dense output
    (rk schemes): a tau cuts the step there (an event inside the step, e.g.
    ``EncounterMonitor.scan``).
    After each call: ``last`` (the Step taken), ``steps``, ``rejected``, ``evaluations`` (totals).  The last step goes back to the controller
    (rk schemes: its last stage is the next step's first when the scene is where it ended).
    """

    def __init__(self, scene: Scene, system, locate=None):
        self.scene = scene
        self.system = system
        self.locate = locate
        self.last: Step | None = None
        self.steps = 0
        self.rejected = 0
        self.evaluations = 0

    def __call__(self) -> None:
        scene, system = self.scene, self.system
        x = scene.positions()
        R = scene.orientations() if system.uses_orientations else None
        last = self.last
        proposal = system.control.dt if last is None else last.dt_next
        state = system.observe(x, R, last)
        step = advance(system, state, proposal, last)
        if self.locate is not None and step.dense is not None:
            tau = self.locate(state, step)
            if tau is not None:
                step = truncated(step, tau)
        start = step.start
        scene.push(start.sphere_forces, start.sphere_torques)
        scene.set_velocities(step.U, step.Om)
        O.dt = step.dt
        self.last = step
        self.steps += 1
        self.rejected += step.rejected
        self.evaluations += step.evaluations


#: the engine the installed PyRunner calls, by id (only the one installed last: O.engines is global)
_INSTALLED: dict = {}
_IDS = itertools.count(1)


_FAILED: dict = {}


def run_installed(key: int) -> None:
    """Call the installed engine ``key`` (the PyRunner's command); its exception is kept for :func:`step`
    (an Exception is not raised into YADE, which would print its traceback: :func:`step` raises it)."""
    try:
        _INSTALLED[key]()
    except Exception as exc:  # noqa: BLE001
        _FAILED[key] = exc
    except BaseException as exc:
        _FAILED[key] = exc
        raise


def step() -> None:
    """``O.step()``; if the engine failed, its own exception is raised (YADE reports any exception of a
    PyRunner as RuntimeError('PyRunner error. ...'), which hides its type)."""
    try:
        O.step()
    except RuntimeError:
        failed = [_FAILED.pop(k) for k in list(_FAILED)]
        if failed:
            raise failed[-1] from None
        raise
    failed = [_FAILED.pop(k) for k in list(_FAILED)]
    if failed:
        raise failed[-1]


def install_engine(engine: StokesianEngine) -> None:
    """Install ForceResetter, a PyRunner calling ``engine`` each step, and NewtonIntegrator.

    A PyRunner command runs in ``__main__``'s namespace, and with YADE's default
    ``updateGlobals=True`` every ``O.step()`` also copies the locals of the Python frame that
    called it into ``__main__`` (docs/yade.md).  So the runner is made with
    ``updateGlobals=False`` and a command that binds no name there: it looks the engine up in
    this module's registry (:func:`run_installed`) through ``__import__``.  Nothing of the
    caller's ``__main__`` is read or written.
    """
    key = next(_IDS)
    _INSTALLED.clear()              # one scene per process: drop the previous engine (and its scene)
    _FAILED.clear()
    _INSTALLED[key] = engine
    command = f"__import__({__name__!r}, fromlist=['run_installed']).run_installed({key})"
    O.engines = [
        ForceResetter(),
        PyRunner(command=command, iterPeriod=1, initRun=True, updateGlobals=False),
        NewtonIntegrator(damping=0.0),
    ]
