"""What ``--help`` and a wrong choice tell a user of ``python -m rus_coach.train`` and ``rus_coach.evaluate``."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("override, choices", [("env=p9", ["p0", "p1"]), ("coaching=nope", ["mixed_rows", "paper"])])
def test_unknown_group_option_lists_the_real_choices_and_no_schema(override, choices):
    from hydra import compose, initialize_config_dir
    from hydra.errors import MissingConfigException

    import rus_coach.train  # noqa: F401  (registers the config schema)

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        with pytest.raises(MissingConfigException) as error:
            compose("train", overrides=[override])
    group = override.split("=")[0]
    listed = str(error.value).split(f"Available options in '{group}':")[1].split("Config search path")[0].split()
    assert listed == choices
