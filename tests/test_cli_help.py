"""What ``--help`` and a wrong choice tell a user of ``python -m rus_coach.train`` and ``rus_coach.evaluate``."""

import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


RECIPES = sorted(path.stem for path in (ROOT / "conf" / "coaching").glob("*.yaml"))


@pytest.mark.parametrize("override, choices", [("env=p9", ["p0", "p1"]), ("coaching=nope", RECIPES)])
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


@dataclass
class _Inner:
    """An inner section."""

    rate: float = 0.5
    """How fast, per step."""


@dataclass
class _Bare:
    size: int = 3


@dataclass
class _Tiny:
    name: str = "abc"
    """The name,
    over two lines."""
    undocumented: int | None = None
    inner: _Inner = field(default_factory=lambda: _Inner(rate=0.25))
    bare: _Bare = field(default_factory=_Bare)
    flags: list[int] = field(default_factory=lambda: [1, 2])
    """Some flags."""
    required: str = "???"
    """Must be given."""


def test_generator_lists_every_field_by_dotted_key_with_doc_and_default():
    from rus_coach.cli.help import config_fields, field_docs, fields_help

    assert field_docs(_Tiny) == {
        "name": "The name, over two lines.",
        "flags": "Some flags.",
        "required": "Must be given.",
    }
    assert config_fields(_Tiny) == [
        ("name", "abc", "The name, over two lines."),
        ("undocumented", "null", ""),
        ("inner", None, "An inner section."),  # a section without a field doc: its class doc
        ("inner.rate", "0.25", "How fast, per step."),  # the section's default object, not the class's
        ("bare", None, ""),
        ("bare.size", "3", ""),
        ("flags", "[1, 2]", "Some flags."),
        ("required", "required", "Must be given."),
    ]
    text = fields_help(_Tiny)
    assert "  undocumented=null\n\n  inner.*: An inner section.\n  inner.rate=0.25\n      How fast, per step." in text
    assert "\n\n  bare.*\n  bare.size=3\n  flags=[1, 2]\n      Some flags." in text


def test_config_groups_are_the_yaml_folders_with_the_primary_defaults(tmp_path):
    from rus_coach.cli.help import config_groups

    for path in ("env/a.yaml", "env/b.yaml", "schedule/x.yaml", "hydra/launcher/l.yaml", "other/train.yaml"):
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text("{}\n")
    (tmp_path / "main.yaml").write_text("defaults:\n  - main_schema\n  - env: b\n  - _self_\n")
    assert config_groups(tmp_path, "main.yaml", exclude=("other",)) == [
        ("env", ["a", "b"], "b"),
        ("hydra/launcher", ["l"], None),
        ("schedule", ["x"], None),
    ]


def _help(module, flag):
    result = subprocess.run([sys.executable, "-m", module, flag], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    return " ".join(result.stdout.split())  # docs are wrapped to the terminal width


def test_train_help_documents_every_field_its_default_and_the_groups():
    from rus_coach.cli.help import field_docs
    from rus_coach.coaching.config import CoachUpdateSection
    from rus_coach.config import EnvSection

    out = _help("rus_coach.train", "--help")
    assert f"coaching.update.kl_coef=1.0 {field_docs(CoachUpdateSection)['kl_coef']}" in out
    assert f"env.phantom=p0 {field_docs(EnvSection)['phantom']}" in out
    assert "env.terminate_quality=5" in out and "logger.wandb.mode=offline" in out
    assert f"coaching: {', '.join(RECIPES)} (default: paper)" in out
    schedules = out.split(" schedule: ", 1)[1].split("(", 1)[0]  # the help is already one line here
    assert {"none", "every_5k", "every_10k", "every_20k", "every_1k"} <= set(schedules.replace(",", " ").split())
    assert "+schedule=OPTION" in out
    assert "schema" not in out.replace("the schema's default", "")


def test_evaluate_help_documents_every_field_and_its_default():
    from rus_coach.cli.help import field_docs
    from rus_coach.evaluate import EvaluateConfig

    out = _help("rus_coach.evaluate", "-h")
    docs = field_docs(EvaluateConfig)
    assert f"checkpoint=required {docs['checkpoint']}" in out
    assert f"env=p0 {docs['env']}" in out and f"trials=10 {docs['trials']}" in out
    assert f"eval_seed=null {docs['eval_seed']}" in out


def test_quality_train_help_documents_the_nested_model_fields():
    from rus_coach.cli.help import field_docs
    from rus_coach.quality.model import QualityNetConfig

    out = _help("rus_coach.quality.train", "--help")
    assert f"model.preset=light {field_docs(QualityNetConfig)['preset']}" in out and "epochs=16" in out
