"""The root of the model tree: the world, the clock, the random generator, the update cycle.

One step (see docs/architecture.md):

1. the world compiles rows and adjacency if the structure changed;
2. every relation adds its forces; the integrator advances bodies (``substeps`` times);
3. agents (components with an ``update(dt)`` method) run their rules in tree order;
   structural edits they make are queued;
4. the queued edits are applied in the order they were made;
5. step observers are notified.

A step is deterministic: randomness comes only from ``model.rng``, seeded by ``seed``.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from zora.core.component import Component
from zora.core.errors import SimulationDiverged, UnstableStep
from zora.core.events import Change
from zora.core.group import Group
from zora.core.hooks import Advising, Agent, Measured, Phased, Settling, Target, Targeted
from zora.core.properties import Property, properties_of
from zora.physics.integrators import INTEGRATORS
from zora.physics.stability import GROUND, StepLimit, StepLimits, step_limits
from zora.physics.step import advance
from zora.physics.threads import ThreadTuner
from zora.physics.world import FIXED, HELD, World


@dataclass
class RunResult:
    """What ``Model.run`` did: steps taken, whether it settled, the final energy, speed."""

    steps: int
    time: float
    stable: bool
    kinetic_energy: float
    wall_seconds: float

    @property
    def steps_per_second(self) -> float:
        return self.steps / self.wall_seconds if self.wall_seconds > 0 else float("inf")


class Model(Group, type_name="zora.Model"):
    """The root group: owns the world (arrays), the clock and the seeded random generator."""

    world: World
    rng: np.random.Generator

    dt = Property("float", 1e-3, unit="s", min=1e-9, max=10.0, doc="time step")
    integrator = Property("choice", "semi-implicit-euler", choices=tuple(INTEGRATORS),
                          doc="time integration scheme")
    substeps = Property("int", 1, min=1, max=10_000, doc="integration substeps per step")
    seed = Property("int", 0, min=0, doc="seed of the model's random generator")
    time = Property("float", 0.0, unit="s", min=0.0, readonly=True, doc="simulated time")
    step_count = Property("int", 0, min=0, readonly=True, doc="steps taken")
    threads = Property("int", 0, min=0, max=1024, saved=False,
                       doc="kernel threads: 0 chooses 1 or all by timing the steps (a busy "
                           "core never collapses a run), n fixes n; results are the same "
                           "bits either way")
    tolerance = Property("float", 1e-6, unit="J", min=0.0,
                         doc="kinetic energy per free body below which the model is at rest")

    def __init__(self, name: str = "model", dt: float = 1e-3,
                 integrator: str = "semi-implicit-euler", substeps: int = 1, seed: int = 0,
                 **props: Any) -> None:
        self.world = World()
        self._next_uid = 1
        self._deferring = False
        self._edits: list[tuple[Callable[[Any], None], Any]] = []
        self._step_observers: list[Callable[[Model], None]] = []
        self._hooked: dict[tuple[type, ...], tuple[int, list[Component]]] = {}
        self._hook_classes: dict[tuple[type, tuple[type, ...]], bool] = {}
        self._threads = ThreadTuner()  # speed only: results are the same bits either way
        super().__init__(name, dt=dt, integrator=integrator, substeps=substeps, seed=seed,
                         **props)
        self._model = self
        self._uid = 0
        self.rng = np.random.Generator(np.random.PCG64(seed))

    # -- the tree -----------------------------------------------------------------------------

    def _adopt(self, node: Component) -> None:
        if node._uid is None:
            node._uid = self._next_uid
            self._next_uid += 1
        else:
            self._next_uid = max(self._next_uid, node._uid + 1)
        node._attach(self)

    @property
    def next_uid(self) -> int:
        """The uid the next component added will get (saved in files as ``next_id``)."""
        return self._next_uid

    @next_uid.setter
    def next_uid(self, value: int) -> None:
        self._next_uid = max(int(value), self._next_uid)

    def _prop_set(self, prop: Property, value: Any) -> None:
        super()._prop_set(prop, value)
        if prop.name == "threads" and "_threads" in self.__dict__:
            self._threads = ThreadTuner(fixed=value or None)

    def _release(self, node: Component) -> None:
        """Called for each component leaving the tree, before its ``_detach``."""

    def _queue_edit(self, edit: Callable[[Any], None], arg: Any) -> None:
        self._edits.append((edit, arg))

    def defer(self, edit: Callable[[], None]) -> None:
        """Run ``edit()`` after the agents of this step (now, if no step is running)."""
        if self._deferring:
            self._edits.append((lambda _: edit(), None))
        else:
            edit()

    def agents(self) -> list[Component]:
        """Components with an ``update(dt)`` method, in tree order."""
        return self._offering(Agent)

    def on_step(self, callback: Callable[[Model], None]) -> Callable[[], None]:
        """Call ``callback(model)`` after every step; returns a function that stops it."""
        self._step_observers.append(callback)
        return lambda: self._step_observers.remove(callback)

    # -- stepping -----------------------------------------------------------------------------

    def step(self) -> None:
        """Advance the model by one step of ``dt`` seconds (the phases of
        docs/architecture.md)."""
        world = self.world
        values = self._values
        world.compile()  # 1. rows and adjacency, only after a structural change
        self._threads.before()  # the agents' kernels run with the tuner's choice too
        try:
            bad = advance(world, INTEGRATORS[values["integrator"]], values["dt"],
                          values["substeps"])  # 2. forces, integration, commit
            self._threads.after()
            if bad.size:
                self._diverged(bad)
            self._tick(values["dt"])
            agents = self.agents()
            if agents:
                self._deferring = True
                try:
                    for agent in agents:  # 3. the agents' rules, in tree order
                        if not agent.removed:
                            agent.update(values["dt"])
                finally:
                    self._deferring = False
                    self._apply_edits()  # 4. their structural edits, in the order made
            for observer in tuple(self._step_observers):  # 5. step observers
                observer(self)
        finally:
            self._threads.restore()  # the caller's kernel threads as they were

    def _tick(self, dt: float) -> None:
        """The clock after a step: ``time`` + dt seconds, ``step_count`` + 1, observers
        told as by ``set_property`` (the values are the engine's own, so not validated:
        that was a fifth of a small model's step)."""
        values = self._values
        old = (values["time"], values["step_count"])
        values["time"] = old[0] + dt
        values["step_count"] = old[1] + 1
        if self._observers:
            self._observers.notify(Change(self, "time", old[0], values["time"]))
            self._observers.notify(Change(self, "step_count", old[1], values["step_count"]))

    def _apply_edits(self) -> None:
        edits, self._edits = self._edits, []
        for edit, arg in edits:
            edit(arg)

    def _diverged(self, rows: np.ndarray) -> None:
        where = self.world.describe_row(int(rows[0]))
        step = self._values["step_count"] + 1
        raise SimulationDiverged(
            f"step {step}: the state of {where} became non-finite "
            f"({rows.size} bodies); the model keeps the state before this step "
            f"(try a smaller dt, more substeps or more damping)",
            step=step, component=where)

    def step_limits(self) -> StepLimits:
        """Bounds on a stable substep (s) for the relations as they are now, and the
        pairs of bodies that set them (``physics/stability.py``)."""
        self.world.compile()
        return step_limits(self.world, self._values["integrator"])

    def check_step(self) -> None:
        """Raise ``UnstableStep`` (one line: what limits it, and what to set) if a step of
        ``dt / substeps`` is longer than one relation allows on its own: the run would
        shake apart for certain."""
        values = self._values
        limit = self.step_limits().unstable_above
        if limit is not None and values["dt"] / values["substeps"] > limit.seconds:
            raise UnstableStep(f"{self._step_text()} is too long: {values['integrator']} "
                               f"is stable only below {limit.seconds:.3g} s with "
                               f"{self._limit_text(limit)}; {self._step_fix(limit)}")

    def step_summary(self) -> dict[str, float | str]:
        """The substep (s) and its bounds (``step_limits``), with what sets each."""
        values = self._values
        limits = self.step_limits()
        out: dict[str, float | str] = {"substep": values["dt"] / values["substeps"]}
        if limits.stable_below is not None:
            out["stable_below"] = limits.stable_below.seconds
            out["stable_below_by"] = self._limit_text(limits.stable_below, at_once=True)
        if limits.unstable_above is not None:
            out["unstable_above"] = limits.unstable_above.seconds
            out["unstable_above_by"] = self._limit_text(limits.unstable_above)
        return out

    def _step_note(self) -> list[str]:
        """A note if the step is longer than every body's relations at once allow."""
        values = self._values
        h = values["dt"] / values["substeps"]
        limits = self.step_limits()
        limit = limits.stable_below
        if limit is None or h <= limit.seconds or (
                limits.unstable_above is not None and h > limits.unstable_above.seconds):
            return []  # short enough, or refused by check_step
        return [f"{self._step_text()} may be too long: with every relation on "
                f"{self._limit_text(limit, at_once=True)} at once, "
                f"{values['integrator']} is stable for certain only below "
                f"{limit.seconds:.3g} s; {self._step_fix(limit)} if the run shakes or "
                f"diverges"]

    def _step_text(self) -> str:
        dt, substeps = self._values["dt"], self._values["substeps"]
        return f"dt = {dt:g} s" + ("" if substeps == 1 else f" / {substeps} substeps")

    def _step_fix(self, limit: StepLimit) -> str:
        dt, substeps = self._values["dt"], self._values["substeps"]
        fix = f"set dt to at most {_round_down(limit.seconds * substeps):g} s"
        more = int(dt / limit.seconds) + 1
        if more <= properties_of(type(self))["substeps"].max:
            fix += f" or substeps to at least {more}"
        return fix

    def _limit_text(self, limit: StepLimit, at_once: bool = False) -> str:
        """What sets ``limit``: the relation, its stiffness and the bodies, for messages
        (``at_once``: a body under all its relations, ``stable_below``)."""
        world = self.world
        mass = world.bodies.col("mass")
        free = world.bodies.col("flags") & (FIXED | HELD) == 0

        def body(row: int) -> str:
            return world.describe_row(row) + ("" if free[row] else " (fixed)")

        owner = world.owners.get(limit.owner)
        if owner is None:
            return (f"the drag on {body(limit.a)} ({_figure(limit.drag_rate)} N s/m per kg of "
                    f"its {_figure(mass[limit.a])} kg)")
        if at_once:
            return (f"{body(limit.a)} ({_figure(limit.stiffness)} N/m in all, most from "
                    f"{owner.label}; {_figure(mass[limit.a])} kg)")
        if limit.b == GROUND:
            return f"{owner.label} ({_figure(limit.stiffness)} N/m on {body(limit.a)}, " \
                   f"{_figure(mass[limit.a])} kg)"
        kg = " and ".join(_figure(mass[r]) for r in (limit.a, limit.b) if free[r])
        return (f"{owner.label} ({_figure(limit.stiffness)} N/m between {body(limit.a)} and "
                f"{body(limit.b)}, {kg} kg)")

    def run(self, steps: int | None = None, *, until_stable: bool = False,
            tolerance: float | None = None, window: int = 100, max_steps: int = 1_000_000,
            progress: Callable[[int], None] | None = None,
            stop: Callable[[], bool] | None = None) -> RunResult:
        """Run ``steps`` steps, or until the model settles.

        Settled means the kinetic energy per free body (J) stays below ``tolerance`` (default:
        the model's ``tolerance`` property) for
        ``window`` consecutive steps and every component with a ``settled()`` method (an
        agent population that still grows or splits, say) says it has settled; at most
        ``max_steps`` steps are taken. A ``dt`` too long for the model's stiffest
        relation is refused before the first step (``check_step``). ``progress``
        is called with the number of steps done so far; ``stop()`` returning true ends the
        run early, between two steps.
        """
        if steps is None and not until_stable:
            raise ValueError("run needs steps=N or until_stable=True")
        if steps is not None and steps < 0:
            raise ValueError("steps must not be negative")
        limit = steps if steps is not None else max_steps
        if limit:
            self.check_step()
        if tolerance is None:
            tolerance = self._values["tolerance"]
        calm = 0
        stable = False
        start = _time.perf_counter()
        done = 0
        ke = self.world.kinetic_energy()
        for done in range(1, limit + 1):
            self.step()
            if until_stable:
                ke = self.world.last_kinetic_energy
                if ke is None or self._values["substeps"] > 1:
                    ke = self.world.kinetic_energy()
                quiet = ke <= tolerance * max(self.world.free_count(), 1)
                calm = calm + 1 if quiet and self._agents_settled() else 0
                if calm >= window:
                    stable = True
                    break
            if progress is not None:
                progress(done)
            if stop is not None and stop():
                break
        else:
            done = limit
        if not until_stable:
            ke = self.world.kinetic_energy()
        return RunResult(steps=done, time=self._values["time"], stable=stable,
                         kinetic_energy=ke, wall_seconds=_time.perf_counter() - start)

    def _agents_settled(self) -> bool:
        return all(node.settled() for node in self._offering(Agent, Settling))

    # -- summaries ----------------------------------------------------------------------------

    def notes(self) -> list[str]:
        """Advice on the model as set up, one line each, from every component that has a
        ``notes()`` method (a scene whose openings are too small for its mesh, say)."""
        return [*self._step_note(),
                *(line for node in self._offering(Advising) for line in node.notes())]

    def targets(self) -> list[Target]:
        """The figures the model's components aim for (metrics at most or at least a
        value), from every component that has a ``targets()`` method."""
        return [t for node in self._offering(Targeted) for t in node.targets()]

    def phases(self) -> dict[str, str]:
        """The phase each component that reports one is in, by name."""
        return {node.name: node.phase() for node in self._offering(Phased)}

    def _offering(self, *hooks: type) -> list[Component]:
        """The components below the model that offer every one of ``hooks`` (protocols of
        core/hooks), in tree order (found again only after the tree changed)."""
        cached = self._hooked.get(hooks)
        if cached is None or cached[0] != self._version:
            # a protocol's isinstance is slow (it reads the class's attributes), and the
            # tree changes often (a column splits): the answer is kept per class
            offers = self._hook_classes
            found = []
            for node in self.walk():
                key = (type(node), hooks)
                if key not in offers:
                    offers[key] = all(isinstance(node, h) for h in hooks)
                if offers[key] and node is not self:
                    found.append(node)
            cached = (self._version, found)
            self._hooked[hooks] = cached
        return cached[1]

    def metrics(self) -> dict[str, Any]:
        """Figures that describe the model's state (extended by applications)."""
        w = self.world
        out: dict[str, Any] = {
            "time_s": self._values["time"],
            "steps": self._values["step_count"],
            "bodies": w.bodies.n,
            "kinetic_energy_J": w.kinetic_energy(),
        }
        for cls, table in w.tables.items():
            out[f"{cls.__name__.lower()}s"] = table.n
        for node in self._offering(Measured):
            out.update(node.metrics())
        return out


def _round_down(seconds: float) -> float:
    """``seconds`` to two significant digits, rounded down (a step that is stable)."""
    scale = 10.0 ** (math.floor(math.log10(seconds)) - 1)
    return math.floor(seconds / scale * (1 - 1e-12)) * scale


def _figure(value: float) -> str:
    """A figure for messages: four significant digits, no exponent (10000, 0.0125)."""
    return np.format_float_positional(float(value), precision=4, fractional=False, trim="-")
