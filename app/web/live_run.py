"""The run the web app shows and its edits act on: a :class:`~app.runs.session.Session` on the
MuJoCo biped, plus what only the web app has (play/pause, speed, the footstep preview).

:class:`LiveRun` owns an open-ended session on a
:class:`~app.runs.walkers.BipedWalker` around its own :class:`robot.biped.Biped`: the session
advances the robot and the planner and records the trace rows exactly as ``stepsafe play``
does; this class only reacts to its rows (pause at a fall, at the path's end, after a single
step; messages; the preview) and implements :class:`app.web.edits.EditTarget`. Only the live
loop's thread calls it, holding the loop's lock.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Sequence

import numpy as np

from app.runs.session import BipedWalker, Session
from app.runs.trace import TraceRow
from app.runs.walkers import check_start
from app.scenes.scene import Scene
from app.scenes.schema import SceneError
from app.web import bounds, edits
from app.web.frame import Snapshot
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import PlannerConfig
from robot.mjcf import foot_geometry


class LiveRun:
    """A scene walked by the MuJoCo biped, one control tick per :meth:`tick`.

    Args:
        scene: the scene to open.
        preview: footsteps planned ahead for the preview.
        speed: simulated seconds per wall second.
        report: where messages go, as ``report(level, text)`` (info, warning, error).
    """

    def __init__(
        self,
        scene: Scene,
        *,
        preview: int,
        speed: float,
        report: Callable[[str, str], None],
    ) -> None:
        from robot.biped import Biped

        self.biped = Biped()
        self.preview_n = edits.SetPreview(preview).value()
        self.speed = edits.SetSpeed(speed).value()
        self.report = report
        self.playing = False
        self.restarts = 0
        """increases at every restart (each restart starts a new trace)"""
        self.touchdown_walls: deque[float] = deque(maxlen=1000)
        """wall time [s] of each tick that ended in a touchdown (the planner's decide in it)"""
        self.replan_walls: deque[float] = deque(maxlen=1000)
        """wall time [s] of each preview re-planned after edits (one fresh decide)"""
        self.open(scene)

    # --- the run ------------------------------------------------------------------------------
    def _start(self, scene: Scene) -> None:
        """Stand at ``scene``'s start; a new trace whose row 0 is that stance and the decision
        taken there."""
        # the whole-body clearance against the scene's obstacles, as stepsafe play measures it
        self.biped.set_obstacles(scene.obstacles)
        self.session = Session(scene, walker=BipedWalker(self.biped), open_ended=True)
        self.restarts += 1
        self.single_step = False
        self.preview: tuple[Footstep, ...] = ()
        self.backup: tuple[Footstep, ...] = ()
        self.preview_stale = False
        row = self.session.tick()  # records the start stance (no simulation)
        assert row is not None
        self._after_touchdown(row)
        self.reanchor()

    def tick(self) -> TraceRow | None:
        """One control tick of the biped; the trace row if a touchdown happened in it."""
        t0 = time.perf_counter()
        row = self.session.tick()
        if row is not None:
            self.touchdown_walls.append(time.perf_counter() - t0)
            self._after_touchdown(row)
        return row

    def _after_touchdown(self, row: TraceRow) -> None:
        """Pause where the run says so and tell the user why; plan the preview again."""
        if row.fallen:
            self.playing = False
            self.report("error", f"the robot fell at t = {row.time:.2f} s: press Reset")
            self.preview = self.backup = ()
            return
        # Infeasible steps and fallbacks are counted in the status panel (Status.not_optimal,
        # Status.fallbacks), not reported one message per step.
        if self.session.reached_end:
            self.playing = False
            self.report("info", f"reached the end of the path at step {row.step}")
        if self.single_step:
            self.playing = self.single_step = False
        self.refresh_preview(replan=False)

    def refresh_preview(self, *, replan: bool = True) -> None:
        """The footsteps ahead, at most :attr:`preview_n` (and :data:`~app.web.edits.
        MAX_PREVIEW`) of them, the committed next footstep first.

        A decision with a horizon (``Decision.plan``) is shown as committed at its touchdown,
        with its backup; after an edit (``replan``) the committed step stands and the rest is
        planned again in the edited scene, rolled out on the footstep map as the planner will
        re-plan at each touchdown (the backup shown stays the committed one). A one-step
        decision is always rolled out so."""
        self.preview_stale = False
        s = self.session
        n = min(self.preview_n, edits.MAX_PREVIEW)
        if s.decision is None or s.fallen or n == 0:
            self.preview = self.backup = ()
            return
        dec = s.decision
        if dec.plan and not replan:
            self.preview = tuple(dec.plan[:n])
        else:
            if dec.plan:
                n = min(n, len(dec.plan))
            later = s.landing.time + self.biped.footstep_map.step_time
            t0 = time.perf_counter()
            rest = s.planner.preview(dec.next_step, later, n - 1) if n > 1 else []
            if replan:
                self.replan_walls.append(time.perf_counter() - t0)
            self.preview = (dec.next_step, *rest)
        self.backup = tuple(dec.backup[: edits.MAX_PREVIEW])

    def reanchor(self) -> None:
        """Restart the pacing here: wall time and simulation time [s] that run in step."""
        self.anchor = (time.perf_counter(), self.biped.time)

    def snapshot(self, *, lagging: bool, edits_done: int) -> Snapshot:
        """Copies of what a frame shows, now."""
        s, planner = self.session, self.session.planner
        inflation = planner.inflation
        return Snapshot(
            restarts=self.restarts,
            time=self.biped.time,
            xpos=self.biped.data.xpos.copy(),
            xquat=self.biped.data.xquat.copy(),
            obstacles=tuple(planner.obstacles),
            path=planner.path,
            inflation=float(inflation.total),
            inflation_parts=tuple(inflation.parts().items()),
            config=planner.config,
            limits=self.limits,
            rows=tuple(s.trace.rows),
            decision=s.decision,
            preview=self.preview,
            backup=self.backup,
            playing=self.playing,
            speed=self.speed,
            fallen=s.fallen,
            reached_end=s.reached_end,
            lagging=lagging,
            preview_n=self.preview_n,
            edits_done=edits_done,
            scene=self.scene,
        )

    # --- edits.EditTarget ---------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.biped.time

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        return tuple(self.session.planner.obstacles)

    @property
    def config(self) -> PlannerConfig:
        return self.session.planner.config

    @property
    def limits(self) -> StepLimits:
        return self.session.walker.limits

    @property
    def fallen(self) -> bool:
        return self.session.fallen

    def robot_points(self) -> np.ndarray:
        return self.biped.collision_points()

    def next_sole(self) -> np.ndarray | None:
        if self.session.decision is None:
            return None
        n = self.session.decision.next_step
        return foot_geometry().corners(n.x, n.y, n.heading)

    def check_body(self, obstacle: Obstacle) -> None:
        """Refuse an obstacle that would overlap any geom of the biped as it is now (the
        points :meth:`robot_points` checks are the soles and the pelvis centre only)."""
        from robot.standing import pose_clearance

        distance, part, _ = pose_clearance(self.biped.data.qpos, [obstacle], self.biped.time)
        if distance < 0.0:
            label = f' "{obstacle.name}"' if obstacle.name else ""
            raise edits.EditError(
                f"obstacle{label}: would be dropped onto the robot's {part} "
                f"(MuJoCo: {-distance:.3f} m into it)"
            )

    def check_start(self, obstacles: Sequence[Obstacle], scene: Scene | None = None) -> None:
        """Refuse obstacles the biped standing at the start of ``scene`` (default: the scene
        as edited so far) would overlap, with ``stepsafe play``'s line
        (:func:`app.runs.walkers.check_start`)."""
        scene = scene if scene is not None else self.session.current_scene()
        try:
            check_start(scene, model="mujoco", obstacles=obstacles)
        except SceneError as exc:
            raise edits.EditError(str(exc)) from None

    # Every change of the scene passes app.web.bounds first, whichever edit makes it.
    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        old = self.obstacles
        bounds.check_obstacles([o for o in obstacles if not any(o is p for p in old)])
        self.session.set_obstacles(obstacles)
        self.preview_stale = True

    def set_path(self, path: FunctionPath | PolylinePath) -> None:
        bounds.check_path(path)
        self.session.set_path(path)
        self.preview_stale = True

    def set_config(self, config: PlannerConfig) -> None:
        bounds.check_config(config, self.limits)
        self.session.set_config(config)
        self.preview_stale = True

    def play(self, *, single_step: bool) -> None:
        self.playing, self.single_step = True, single_step
        self.reanchor()

    def pause(self) -> None:
        self.playing = False

    def restart(self, scene: Scene | None = None) -> None:
        """Back to the start of ``scene`` (default: the scene as edited so far)."""
        self.playing = False
        self._start(scene if scene is not None else self.session.current_scene())

    def set_speed(self, speed: float) -> None:
        self.speed = speed
        self.reanchor()

    def set_preview(self, n: int) -> None:
        self.preview_n = n
        self.preview_stale = True

    def open(self, scene: Scene) -> None:
        self.check_start(scene.obstacles, scene)  # refused: the open scene stays
        self.playing = False
        self.scene = scene
        self._start(scene)
