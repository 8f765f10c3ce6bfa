"""A person as the coach (``coach=human``): the rollout on the coaching console, the person's correction back.

``HumanCoach`` implements ``Coach`` through a ``ConsoleServer``: before each
correction the session shows it the trajectory so far (``observe``: B-mode
frames, the network's and the ground truth's rating per step), the coach
publishes that to the console and waits for the person's answer. A correction
goes back to the session like the synthetic coach's; "done" ends the session
with the corrections made so far, "skip" (or no answer within ``timeout_s``)
skips it. Corrections are limited as the synthetic coach's are (a fraction
``max_magnitude`` of each component's half-range), checked by the server.
"""

from __future__ import annotations

import queue
import time

import warnings

import cv2
import numpy as np

from rus_coach.coaching.coach import GROUPS, Coach, SessionEnded, SessionSkipped, UndoCorrection
from rus_coach.coaching.console.server import ConsoleServer
from rus_coach.sim.task import ACTION_LIMITS
from rus_coach.runtime.rendering import offscreen_renderer


def correction_group(a_c: np.ndarray) -> str:
    """The ``GROUPS`` name of the components a correction moves, or ``mixed`` when it moves several groups."""
    moved = [name for name, idx in GROUPS.items() if np.any(np.asarray(a_c)[list(idx)] != 0)]
    return moved[0] if len(moved) == 1 else "mixed"


def png(image: np.ndarray) -> bytes:
    """A B-mode image ([H, W], floats in [0, 1] or uint8) as PNG bytes."""
    image = np.squeeze(np.asarray(image))  # [H, W] whatever channel axes the env keeps
    if image.ndim != 2:
        raise ValueError(f"a B-mode frame must be one grey image, got shape {np.shape(image)}")
    if image.dtype != np.uint8:
        image = np.clip(image * 255.0, 0, 255).astype(np.uint8)
    ok, encoded = cv2.imencode(".png", image)
    if not ok:
        raise ValueError("the frame could not be encoded as PNG")
    return encoded.tobytes()


class RobotView:
    """Renders the recorded steps of a rollout (the robot over the phantom, the ``overview`` camera) where offscreen
    GL works; elsewhere (no GL) it warns once and gives no frames, and the console shows the B-mode alone."""

    def __init__(self, physics, height: int = 240, width: int = 320) -> None:
        self.physics = physics
        self.renderer = None
        try:
            self.renderer = offscreen_renderer(physics.model, height, width)
        except Exception as error:  # no offscreen GL context on this machine
            warnings.warn(f"no offscreen GL for the console's robot view ({error}); it shows the B-mode only")

    def frames(self, joint_pos: np.ndarray) -> list[bytes]:
        """PNG frames of the arm at each row of ``joint_pos`` [T, 7] (none without GL)."""
        if self.renderer is None:
            return []
        frames = []
        for q in np.asarray(joint_pos, float):
            self.renderer.update_scene(self.physics.posed_copy(q), camera="overview")
            ok, encoded = cv2.imencode(".png", cv2.cvtColor(self.renderer.render(), cv2.COLOR_RGB2BGR))
            frames.append(encoded.tobytes())
        return frames

    def close(self) -> None:
        """Free the GL context (where there is one); later ``frames`` give none."""
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None


class HumanCoach(Coach):
    """The person at the coaching console.

    Args:
        server: the console server the person has open.
        timeout_s: seconds to wait for each answer before the session is skipped.
        max_magnitude: largest correction of a component, a fraction of its half-range.
        announce: called with the console's URL when a session waits (default: print it).
        robot_view: renders the robot at each step (``RobotView``; None: the B-mode only).
    """

    def __init__(
        self,
        server: ConsoleServer,
        timeout_s: float,
        max_magnitude: float = 1.0,
        announce=print,
        robot_view: RobotView | None = None,
    ) -> None:
        self.server, self.timeout_s, self.announce = server, float(timeout_s), announce
        self.robot_view = robot_view
        half = (ACTION_LIMITS[:, 1] - ACTION_LIMITS[:, 0]) / 2 * max_magnitude
        self.limits = [[-float(h), float(h)] for h in half]
        self.session = 0
        self.training_step = 0
        self.rollout: dict = {}
        self.frames: list[bytes] = []
        self.preview = None
        self.applied = 0
        """Corrections applied (and not undone) in this session."""
        self._seen: dict | None = None
        self.round_trip_s: list[float] = []
        """Seconds from showing a rollout to the person's answer, per answer."""

    def start_session(self, training_step: int, preview=None) -> None:
        self.session += 1
        self.training_step, self.preview, self.applied = training_step, preview, 0
        self.announce(f"coaching session {self.session} at step {training_step}: open {self.server.url}")

    def observe(self, rollout) -> None:
        """The trajectory the next correction is about: its frames and ratings per step."""
        self.frames, self.rollout = self._show(rollout)
        robot = self.robot_view.frames(rollout.get(("next", "joint_pos"))[:, 0].numpy()) if self.robot_view else []
        self.server.robot_frames = robot
        self.rollout["robot_frames"] = len(robot)

    @staticmethod
    def _show(rollout) -> tuple[list[bytes], dict]:
        """A rollout's PNG frames and its ratings per step (the network's where the env rates, the ground truth's)."""
        next_ = rollout.get("next")
        frames = [png(frame) for frame in next_.get("image")[:, 0].numpy()] if "image" in next_.keys() else []
        return frames, {
            "quality": next_.get("quality")[:, 0, 0].tolist() if "quality" in next_.keys() else None,
            "quality_gt": next_.get("quality_gt")[:, 0, 0].tolist(),
        }

    def seen(self) -> dict | None:
        return self._seen

    def end_session(self) -> None:
        """The session is over (its corrections reached a high-quality image, or their number): the page waits."""
        self.server.publish(None)

    def close(self) -> None:
        """Training is over: the console stops serving (open pages are told) and the robot view's GL context goes."""
        try:
            self.server.close()
        finally:
            if self.robot_view is not None:
                self.robot_view.close()

    def correct(self, targets: np.ndarray, quality: np.ndarray, t_c: int | None = None) -> tuple[int, np.ndarray, str]:
        view = {
            "type": "rollout",
            "session": self.session,
            "training_step": self.training_step,
            "steps": len(targets),
            "focus": t_c,
            "frames": len(self.frames),
            "limits": self.limits,
            **self.rollout,
        }
        shown = time.perf_counter()
        self.server.publish(view, self.frames)
        previews = 0
        while True:
            try:
                answer = self.server.answers.get(timeout=self.timeout_s)
            except queue.Empty:
                self.server.publish(None)
                raise SessionSkipped(f"no answer within coaching.coach.timeout_s={self.timeout_s:g} s") from None
            if answer.get("serial") != view["serial"]:  # checked against the view before this one
                continue
            if answer["type"] == "preview" and self.preview is None:
                self.server.send({"type": "error", "message": "this session offers no preview"})
                continue
            if answer["type"] == "preview":  # executed from the session's start, shown, nothing kept
                frames, ratings = self._show(self.preview(answer["t_c"], answer["a_c"]))
                self.server.send(
                    {
                        "type": "preview",
                        "session": self.session,
                        "t_c": answer["t_c"],
                        "a_c": answer["a_c"],
                        "frames": len(frames),
                        **ratings,
                    },
                    frames,
                )
                previews += 1
                continue
            if answer["type"] == "undo" and self.applied == 0:
                self.server.send({"type": "error", "message": "nothing to undo: no correction applied in this session"})
                continue
            break
        self.round_trip_s.append(time.perf_counter() - shown)
        if answer["type"] in ("skip", "done", "undo"):
            self.server.publish(None)
        if answer["type"] == "skip":
            raise SessionSkipped("skipped by the coach")
        if answer["type"] == "done":
            raise SessionEnded("ended by the coach")
        if answer["type"] == "undo":
            self.applied -= 1
            raise UndoCorrection()
        self.applied += 1
        self._seen = {
            "quality": self.rollout["quality"],
            "quality_gt": self.rollout["quality_gt"],
            "focus": t_c,
            "previews": previews,
            "answer_s": round(self.round_trip_s[-1], 3),
        }
        a_c = np.asarray(answer["a_c"], float)
        return answer["t_c"], a_c, correction_group(a_c)
