"""coach=human: the console's server, its checks of what a person sends, and a run coached through its websocket."""

import asyncio
import json
import os
import subprocess
import sys
import threading

import aiohttp
import numpy as np
import pytest

from conftest import COACHED, ROOT, console_url, start_human_run
from rus_coach.coaching.coach import Coach, SessionSkipped
from rus_coach.coaching.console.server import ConsoleServer, check_message
from rus_coach.coaching.human_coach import HumanCoach, correction_group
from rus_coach.coaching.session import run_session
from rus_coach.envs import make_env

LIMITS = [[-0.05, 0.05], [-0.03, 0.03], [-0.2, 0.2], [-0.2, 0.2], [-0.5, 0.5], [-12.5, 12.5]]
VIEW = {"type": "rollout", "session": 1, "steps": 50, "limits": LIMITS}


def _correction(t_c=10, a_c=(0.01, 0, 0, 0, 0, 0), **extra):
    return json.dumps({"type": "correct", "t_c": t_c, "a_c": list(a_c), **extra})


def test_a_valid_correction_passes_the_check():
    assert check_message(_correction(), VIEW) == {
        "type": "correct",
        "t_c": 10,
        "a_c": [0.01, 0, 0, 0, 0, 0],
        "serial": None,
    }
    assert check_message('{"type": "done", "session": 1}', VIEW) == {"type": "done", "serial": None}


@pytest.mark.parametrize(
    "raw, view, message",
    [
        ("{oops", VIEW, "not JSON"),
        ('{"type": "jump"}', VIEW, "type must be one of correct, preview, undo, done, skip"),
        (_correction(), None, "no session is waiting"),
        (_correction(session=0), VIEW, "session 0 is over"),
        (_correction(t_c=50), VIEW, r"t_c=50: the correction point must be a step of the rollout, 0..49"),
        (_correction(t_c=True), VIEW, "t_c=True"),
        (_correction(a_c=(0, 0, 0)), VIEW, "a_c must be six finite numbers"),
        (_correction(a_c=(0.2, 0, 0, 0, 0, 0)), VIEW, r"a_c x=0.2: outside the correction limits \[-0.05, 0.05\]"),
        (_correction(a_c=(0, 0, 0, 0, 0, 40)), VIEW, r"a_c fz=40: outside the correction limits"),
        (_correction(a_c=(0,) * 6), VIEW, "a_c is all zero"),
        ('{"type": "correct", "t_c": 1, "a_c": [1' + "0" * 400 + ", 0, 0, 0, 0, 0]}", VIEW, "six finite numbers"),
        ("[" * 100000 + "]" * 100000, VIEW, "not JSON"),
        (_correction(serial=3), {**VIEW, "serial": 4}, "the rollout on show has changed"),
    ],
)
def test_what_a_person_sends_wrong_is_refused_saying_what_is_allowed(raw, view, message):
    with pytest.raises(ValueError, match=message):
        check_message(raw, view)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("port", 70000, "coaching.coach.port=70000 is not allowed: an integer 0..65535"),
        ("timeout_s", 0, "coaching.coach.timeout_s=0"),
        ("host", " ", "coaching.coach.host"),
        ("timeout_s", float("inf"), "a finite number of seconds"),
    ],
)
def test_the_console_settings_are_checked_before_any_work(field, value, message):
    from rus_coach.coaching.config import CoachSection
    from rus_coach.cli.validation import ConfigError

    with pytest.raises(ConfigError, match=message):
        CoachSection(kind="human", **{field: value})


def test_a_correction_is_grouped_by_the_components_it_moves():
    assert correction_group(np.array([0.01, 0, 0, 0, 0, 0])) == "position"
    assert correction_group(np.array([0, 0, 0, 0, 0, 2.0])) == "force"
    assert correction_group(np.array([0.01, 0, 0.1, 0, 0, 0])) == "mixed"


async def _get(url):
    async with aiohttp.ClientSession() as session, session.get(url) as response:
        return response.status, await response.text()


async def _next(socket, kind):
    """The next message of type ``kind`` (a page that connects as a rollout is published may get it twice)."""
    while True:
        message = await socket.receive_json()
        if message["type"] == kind:
            return message


def test_the_server_answers_only_with_its_token_and_checks_socket_messages():
    server = ConsoleServer()
    try:
        base = f"http://127.0.0.1:{server.port}"
        assert asyncio.run(_get(f"{base}/?token=wrong"))[0] == 403
        assert asyncio.run(_get(f"{base}/"))[0] == 403
        assert asyncio.run(_get(f"{base}/frame/0.png?token=wrong"))[0] == 403
        assert asyncio.run(_get(f"{base}/?token=%C3%A9t%C3%A9"))[0] == 403  # not ASCII: refused, no error
        assert asyncio.run(_get(f"{base}/frame/%C2%B2.png?token={server.token}"))[0] == 404
        status, page = asyncio.run(_get(server.url))
        assert status == 200 and "Coaching console" in page

        async def talk():
            async with aiohttp.ClientSession() as session:
                with pytest.raises(aiohttp.WSServerHandshakeError):
                    await session.ws_connect(f"{base}/ws?token=wrong")
                async with session.ws_connect(f"{base}/ws?token={server.token}") as socket:
                    await asyncio.get_running_loop().run_in_executor(None, server.publish, dict(VIEW), [b"png"])
                    assert (await socket.receive_json())["type"] == "rollout"
                    await socket.send_str(_correction(a_c=(1.0, 0, 0, 0, 0, 0), session=1))
                    refused = await _next(socket, "error")
                    assert "outside the correction limits" in refused["message"]
                    assert server.answers.empty()  # never reaches the trainer
                    await socket.send_str(_correction(session=1))
                    assert (await _next(socket, "ack")) == {"type": "ack", "kind": "correct"}

        asyncio.run(talk())
        assert server.answers.get_nowait()["t_c"] == 10
    finally:
        server.close()


def _person(server, answers, seen, sessions=1):
    """A person at the console (a websocket client in its own thread): on each rollout, the next answer."""

    async def run():
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(f"http://127.0.0.1:{server.port}/ws?token={server.token}") as socket:
                pending = list(answers)
                while pending:
                    message = await socket.receive_json()
                    if message.get("type") != "rollout":
                        continue
                    seen.append(message)
                    await socket.send_str(json.dumps({**pending.pop(0), "session": message["session"]}))

    thread = threading.Thread(target=lambda: asyncio.run(run()), daemon=True)
    thread.start()
    return thread


def test_a_session_executes_the_persons_correction_and_ends_when_they_say_done():
    env = make_env("p0", batch_size=1, seed=0)
    server = ConsoleServer()
    try:
        coach = HumanCoach(server, timeout_s=60, announce=lambda text: None)
        seen = []
        person = _person(
            server, [{"type": "correct", "t_c": 20, "a_c": [0.0, 0.0, 0.0, 0.0, 0.0, 3.0]}, {"type": "done"}], seen
        )
        result = run_session(env, _still_policy(), coach, training_step=100, mu=1.0, max_corrections=5, steps=30)
        person.join(timeout=30)
        assert len(result.corrections) == 1
        logged = result.corrections[0]
        assert logged.a_c == [0.0, 0.0, 0.0, 0.0, 0.0, 3.0] and logged.group == "force" and logged.t_c_asked == 20
        assert seen[0]["steps"] == 30 and len(seen[0]["quality_gt"]) == 30 and seen[0]["frames"] == 30
        assert coach.round_trip_s and all(t > 0 for t in coach.round_trip_s)
    finally:
        server.close()


def test_no_answer_within_the_timeout_skips_the_session():
    env = make_env("p0", batch_size=1, seed=0)
    server = ConsoleServer()
    try:
        coach = HumanCoach(server, timeout_s=0.2, announce=lambda text: None)
        with pytest.raises(SessionSkipped, match="no answer within coaching.coach.timeout_s=0.2 s"):
            run_session(env, _still_policy(), coach, training_step=100, mu=1.0, max_corrections=5, steps=10)
        assert server.view is None  # the page is told the session is over
    finally:
        server.close()


def _still_policy():
    """A policy that keeps the probe where it is (zero increments)."""
    import torch

    def policy(td):
        return td.set("action", torch.zeros(1, 6))

    return policy


def test_training_with_coach_human_waits_for_the_person_and_goes_on(tmp_path):
    run = tmp_path / "human"
    process = start_human_run(run, timeout_s=60)
    try:
        url = console_url(process)  # the run prints the console's URL when a session waits
        port, token = url.split(":")[2].split("/")[0], url.split("token=")[1]
        server = type("Server", (), {"port": port, "token": token})
        seen = []
        person = _person(
            server,
            [
                {"type": "correct", "t_c": 25, "a_c": [0.01, 0.0, 0.0, 0.0, 0.0, 0.0]},
                {"type": "done"},
                {"type": "skip"},
            ],
            seen,
        )
        person.join(timeout=300)
        assert process.wait(timeout=300) == 0, process.stderr.read()
        # the console and the robot view's GL context were closed with the run, not torn down at exit
        assert "Exception ignored" not in process.stderr.read()
    finally:
        process.kill()
    rows = (run / "coaching.csv").read_text().splitlines()
    header = rows[0].split(",")
    first, second = (dict(zip(header, r.split(","))) for r in rows[1:3])
    assert first["coach_corrections"] == "1" and int(first["coach_buffer_rows"]) > 0  # R^c grew
    assert second["coach_skipped"] == "1" and second["coach_sessions"] == "1"
    corrections = [json.loads(line) for line in (run / "corrections.jsonl").read_text().splitlines()]
    assert [c["a_c"] for c in corrections] == [[0.01, 0.0, 0.0, 0.0, 0.0, 0.0]] and corrections[0]["t_c_asked"] == 25
    assert (run / "status.json").is_file()  # the run went on to the end
    # the person's run replays: their correction, their "done", their skip
    from conftest import train_tiny
    from test_replay_coach import _rows

    source = tmp_path / "person.jsonl"
    source.write_text((run / "corrections.jsonl").read_text())
    train_tiny(tmp_path / "replayed", *COACHED, "logger.video=false", "coach=replay", f"coaching.coach.path={source}")
    for table in ("coaching.csv", "metrics.csv"):
        assert _rows(tmp_path / "replayed" / table) == _rows(run / table), table


def _session(coach, max_corrections=5, seed=0):
    return run_session(
        make_env("p0", batch_size=1, seed=seed),
        _still_policy(),
        coach,
        training_step=100,
        mu=1.0,
        max_corrections=max_corrections,
        steps=30,
    )


def test_the_synthetic_coachs_correction_given_at_the_console_makes_the_same_coach_rows():
    from rus_coach.coaching.coach import SyntheticCoach
    from rus_coach.coaching.program import storable

    env = make_env("p0", batch_size=1, seed=0)
    synthetic = run_session(
        env,
        _still_policy(),
        SyntheticCoach(env.phantom, seed=1),
        training_step=100,
        mu=1.0,
        max_corrections=1,
        steps=30,
    )
    (correction,) = synthetic.corrections
    server = ConsoleServer()
    try:
        person = _person(server, [{"type": "correct", "t_c": correction.t_c_asked, "a_c": correction.a_c}], [])
        human = _session(HumanCoach(server, timeout_s=60, announce=lambda text: None), max_corrections=1)
        person.join(timeout=30)
        assert server.view is None  # the session is over (its one correction): the page is told so
    finally:
        server.close()
    assert human.corrections[0].t_c == correction.t_c and human.corrections[0].window == correction.window
    ours, theirs = (storable(r.preferred_segment(), is_coach=True) for r in (human, synthetic))
    assert ours.keys() == theirs.keys() and all((ours[k] == theirs[k]).all() for k in ours.keys(True, True))


class _Scripted(Coach):
    """A coach that gives one correction and then ends the session (the reference for previews and undo)."""

    def __init__(self, t_c, a_c):
        self.answers = [(t_c, np.asarray(a_c, float), "force")]

    def correct(self, targets, quality, t_c=None):
        from rus_coach.coaching.coach import SessionEnded

        if not self.answers:
            raise SessionEnded("done")
        return self.answers.pop(0)


def test_previews_and_an_undo_leave_no_trace_in_the_session():
    kept = {"type": "correct", "t_c": 22, "a_c": [0.0, 0.0, 0.0, 0.0, 0.0, 4.0]}
    server = ConsoleServer()
    seen = []
    try:
        answers = [
            {"type": "undo"},  # nothing to undo yet: an error on the page, the session waits on
            {"type": "preview", "t_c": 12, "a_c": [0.02, 0.0, 0.0, 0.0, 0.0, 0.0]},
            {"type": "correct", "t_c": 12, "a_c": [0.02, 0.0, 0.0, 0.0, 0.0, 0.0]},
            {"type": "undo"},
            kept,
            {"type": "done"},
        ]
        messages = []
        person = _person_logging(server, answers, seen, messages)
        result = _session(HumanCoach(server, timeout_s=60, announce=lambda text: None))
        person.join(timeout=60)
    finally:
        server.close()
    assert any(m["type"] == "error" and "nothing to undo" in m["message"] for m in messages)
    previews = [m for m in messages if m["type"] == "preview"]
    assert len(previews) == 1 and previews[0]["frames"] == 30 and len(previews[0]["quality_gt"]) == 30
    assert [c.a_c for c in result.corrections] == [kept["a_c"]]
    assert result.corrections[0].seen["previews"] == 0 and len(result.corrections[0].seen["quality_gt"]) == 30
    reference = _session(_Scripted(kept["t_c"], kept["a_c"]))
    for key in ("target_pose", "quality_gt", "force"):
        assert (result.coach_transitions["next", key] == reference.coach_transitions["next", key]).all(), key


def _person_logging(server, answers, seen, messages):
    """Like ``_person``, answering after each rollout, preview or error, and keeping every message it got."""

    async def run():
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(f"http://127.0.0.1:{server.port}/ws?token={server.token}") as socket:
                pending, current = list(answers), None
                while pending:
                    message = await socket.receive_json()
                    messages.append(message)
                    if message.get("type") == "rollout":
                        current = message["session"]
                        seen.append(message)
                    elif message.get("type") not in ("preview", "error") or current is None:
                        continue
                    await socket.send_str(json.dumps({**pending.pop(0), "session": current}))

    thread = threading.Thread(target=lambda: asyncio.run(run()), daemon=True)
    thread.start()
    return thread


def test_without_a_display_glfw_is_not_tried_and_the_robot_view_is_left_out(tmp_path):
    """MuJoCo imported before rus_coach could choose its backend falls back to GLFW, which without a display
    fails to open a context and aborts the process at the second try: the robot view is then skipped, said each time."""
    script = (
        "import warnings, mujoco\n"  # mujoco first: rus_coach cannot choose any more
        "from rus_coach.runtime.rendering import why_no_offscreen_gl\n"
        "from rus_coach.envs import make_env\n"
        "from rus_coach.coaching.human_coach import RobotView\n"
        "physics = make_env('p0', batch_size=1, seed=0).physics(0)\n"
        "with warnings.catch_warnings(record=True) as caught:\n"
        "    warnings.simplefilter('always')\n"
        "    views = [RobotView(physics), RobotView(physics)]\n"
        "print(why_no_offscreen_gl() is None, [v.renderer for v in views], "
        "sum('GLFW without a display' in str(w.message) for w in caught))\n"
    )
    env = {
        k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")
    }
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "[None,", "None]", "2"]


def test_closing_the_human_coach_stops_its_console_and_frees_the_robot_view():
    import urllib.error
    import urllib.request

    from rus_coach.coaching.human_coach import RobotView

    server = ConsoleServer()
    coach = HumanCoach(
        server,
        timeout_s=1,
        announce=lambda text: None,
        robot_view=RobotView(make_env("p0", batch_size=1, seed=0).physics(0)),
    )
    with urllib.request.urlopen(server.url, timeout=10) as page:
        assert page.status == 200
    coach.close()
    with pytest.raises(urllib.error.URLError):
        urllib.request.urlopen(server.url, timeout=5)
    assert coach.robot_view.renderer is None and coach.robot_view.frames(np.zeros((2, 7))) == []
    coach.close()  # twice is harmless


def test_the_robot_view_renders_each_step_where_offscreen_gl_works_and_is_left_out_elsewhere():
    import warnings

    from rus_coach.coaching.human_coach import RobotView

    env = make_env("p0", batch_size=1, seed=0)
    joint_pos = env.rollout(3)["next", "joint_pos"][0].numpy()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        view = RobotView(env.physics(0))
    frames = view.frames(joint_pos)
    if view.renderer is None:  # this machine has no offscreen GL: said once, no frames, nothing else changes
        assert frames == [] and any("no offscreen GL" in str(w.message) for w in caught)
    else:
        assert len(frames) == 3 and all(f.startswith(b"\x89PNG") for f in frames)
    before = env.physics(0).data.qpos.copy()
    posed = env.physics(0).posed_copy(joint_pos[0] + 0.1)
    assert (env.physics(0).data.qpos == before).all() and not (posed.qpos == before).all()
