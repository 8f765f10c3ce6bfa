"""``--help`` of the command-line entry points, generated from their config dataclasses and ``conf/``.

Each field is listed by its dotted key (``env.phantom``, ``coaching.update.kl_coef``)
with its default and its doc: the string literal written right after the field in
the class body, which Python drops at runtime and :func:`field_docs` reads back
from the source with ``ast``. Config groups (``env=p1``, ``coaching=mixed_rows``,
``+schedule=every_10k``) and their options are read from the yaml files under
``conf/``. Nothing here is a copy to keep in step: a new field, doc or option
shows up by itself.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import os
import sys
import textwrap
import typing
from pathlib import Path

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
HELP_FLAGS = ("--help", "-h")
WIDTH = 100


def one_line(text: str) -> str:
    """A docstring as one plain line: whitespace collapsed, reST ``literal`` marks dropped."""
    return " ".join(text.replace("``", "").split())


def _class_node(cls: type) -> ast.ClassDef:
    return ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0]


def class_doc(cls: type) -> str:
    """The docstring written in the class body, as :func:`one_line` ('' without one: not the signature that
    ``dataclass`` puts in ``__doc__`` then)."""
    return one_line(ast.get_docstring(_class_node(cls)) or "")


def field_docs(cls: type) -> dict[str, str]:
    """The doc of each field of dataclass ``cls`` (and its dataclass bases): the string literal right after it,
    as :func:`one_line`. Fields without one are absent."""
    docs: dict[str, str] = {}
    for klass in reversed([k for k in cls.__mro__ if dataclasses.is_dataclass(k)]):
        body = _class_node(klass).body
        for statement, after in zip(body, body[1:]):
            if (
                isinstance(statement, ast.AnnAssign)
                and isinstance(statement.target, ast.Name)
                and isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            ):
                docs[statement.target.id] = one_line(after.value.value)
    return docs


def _default(field: dataclasses.Field):
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return dataclasses.MISSING


def _shown(value) -> str:
    """A default as it is written on the command line (OmegaConf's spelling)."""
    if value is dataclasses.MISSING or value == "???":
        return "required"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    return str(value) if not isinstance(value, str) or value else "''"


def config_fields(cls: type, prefix: str = "", defaults=None) -> list[tuple[str, str | None, str]]:
    """``(dotted key, default or None for a section, doc)`` of every field of dataclass ``cls``, depth first;
    a nested dataclass is a section row followed by its own fields. ``defaults``: an instance whose values
    are the defaults (a section's default object); otherwise the fields' own."""
    docs, hints = field_docs(cls), typing.get_type_hints(cls)
    rows = []
    for field in dataclasses.fields(cls):
        key = prefix + field.name
        value = getattr(defaults, field.name) if defaults is not None else _default(field)
        kind = hints.get(field.name)
        if dataclasses.is_dataclass(kind):
            doc = docs.get(field.name) or class_doc(kind)
            rows.append((key, None, doc))
            rows.extend(config_fields(kind, f"{key}.", value if dataclasses.is_dataclass(value) else None))
        else:
            rows.append((key, _shown(value), docs.get(field.name, "")))
    return rows


def _wrapped(text: str, indent: str, first: str | None = None) -> str:
    """``text`` filled to :data:`WIDTH`, ``first`` (default ``indent``) before its first line and ``indent``
    before the others."""
    return textwrap.fill(
        text, WIDTH, initial_indent=indent if first is None else first, subsequent_indent=indent, break_on_hyphens=False
    )


def fields_help(cls: type) -> str:
    """The field listing of :func:`config_fields`: ``key=default`` with the doc indented below it."""
    lines = []
    for key, default, doc in config_fields(cls):
        if default is None:
            lines.append("\n" + (_wrapped(doc, " " * 6, f"  {key}.*: ") if doc else f"  {key}.*"))
            continue
        lines.append(f"  {key}={default}")
        if doc:
            lines.append(_wrapped(doc, " " * 6))
    return "\n".join(lines)


def config_groups(
    conf_dir: Path = CONF_DIR, primary: str = "train.yaml", exclude: tuple[str, ...] = ()
) -> list[tuple[str, list[str], str | None]]:
    """``(group, options, default option or None)`` of each folder of yaml files under ``conf_dir`` (a group:
    ``env``, ``hydra/launcher``), sorted; the defaults are those of the ``defaults:`` list of ``primary``.
    ``exclude``: folders that are not groups of this app (another app's primary config)."""
    from omegaconf import OmegaConf

    chosen = {}
    for entry in OmegaConf.to_container(OmegaConf.load(conf_dir / primary)).get("defaults", []):
        if isinstance(entry, dict):  # "override hydra/job_logging: X" chooses the default of a Hydra group
            chosen.update({str(group).removeprefix("override "): str(option) for group, option in entry.items()})
    groups = []
    for folder in sorted({path.parent for path in conf_dir.rglob("*.yaml")} - {conf_dir}):
        group = folder.relative_to(conf_dir).as_posix()
        if group.split("/")[0] in exclude:
            continue
        options = sorted(path.stem for path in folder.glob("*.yaml"))
        groups.append((group, options, chosen.get(group)))
    return groups


def groups_help(groups: list[tuple[str, list[str], str | None]]) -> str:
    lines = []
    for group, options, default in groups:
        if default is not None:
            how = f"default: {default}"
        elif group.startswith("hydra/"):
            how = f"default: Hydra's own; select with {group}=OPTION"
        else:
            how = f"none by default; add one with +{group}=OPTION"
        lines.append(_wrapped(f"{group}: {', '.join(options)} ({how})", " " * 6, "  "))
    return "\n".join(lines)


def config_help(usage: str, summary: str, cls: type, groups: str = "", epilog: str = "") -> str:
    """A CLI's help: usage line, summary, its config groups (:func:`groups_help`, if any) and every field of
    dataclass ``cls``."""
    parts = [f"usage: {usage}", "", _wrapped(one_line(summary), ""), ""]
    if groups:
        parts += ["Config groups (conf/): an option sets several fields at once", groups, ""]
    default = "the schema's default, which a group option may change" if groups else "the default"
    parts += [f"Fields (KEY=VALUE; shown: {default}):", fields_help(cls)]
    return "\n".join(parts + (["", epilog] if epilog else []))


def help_requested(argv: list[str] | None = None) -> bool:
    """Whether the command line asks for help (``--help`` or ``-h``)."""
    return any(arg in HELP_FLAGS for arg in (sys.argv[1:] if argv is None else argv))


def print_to_closed_pipe(text: str) -> None:
    """Print ``text`` to stdout; a reader that has gone (``--help | head -1``) ends the writing quietly instead of
    a ``BrokenPipeError`` traceback (and stdout goes to /dev/null, so that the exit's flush does not fail again)."""
    try:
        print(text)
        sys.stdout.flush()
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def exit_with_help(build, argv: list[str] | None = None) -> None:
    """Print ``build()`` and exit 0 if the command line asks for help (a reader that stops early, as ``head``
    does, is no error: :func:`print_to_closed_pipe`); otherwise return."""
    if help_requested(argv):
        print_to_closed_pipe(build())
        raise SystemExit(0)
