"""rus_coach.cli.ending: a command ends as Python ends it, less the last collections (every entry point's first
call; benchmarks/process_exit.py times it)."""

import subprocess
import sys

import pytest

from conftest import ROOT

SCRIPT = """
import atexit, gc, sys
from rus_coach.cli.ending import freeze_at_exit
if sys.argv[1] == "freeze":
    freeze_at_exit()
atexit.register(lambda: print("handler ran, frozen:", gc.get_freeze_count(), flush=True))
class Cycle:
    def __init__(self):
        self.me = self
    def __del__(self):
        print("cycle collected", flush=True)
Cycle()
gc.disable()  # no collection before the end
sys.exit(3)
"""


@pytest.mark.parametrize("arm", ["freeze", "plain"])
def test_a_frozen_command_runs_its_exit_handlers_keeps_its_status_and_skips_only_the_last_collection(arm):
    result = subprocess.run([sys.executable, "-c", SCRIPT, arm], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 3 and result.stderr == ""
    lines = result.stdout.splitlines()
    assert lines[0] == "handler ran, frozen: 0"  # a handler registered later still runs, before the freeze
    assert ("cycle collected" in lines) == (arm == "plain")  # the teardown's collection: Python's own only


def test_every_entry_point_freezes_at_exit():
    mains = [*ROOT.glob("rus_coach/**/*.py"), *ROOT.glob("benchmarks/*.py"), *ROOT.glob("experiments/*.py")]
    commands = [path for path in mains if 'if __name__ == "__main__":' in path.read_text()]
    assert len(commands) > 20
    for path in commands:
        block = path.read_text().split('if __name__ == "__main__":', 1)[1]
        assert "freeze_at_exit()" in block, f"{path.relative_to(ROOT)} ends without freeze_at_exit"
