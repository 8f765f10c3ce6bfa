"""C++ extensions compiled on first use: the SAC step (``losses/native_sac.cpp``) and the cells' physics stepping
(``envs/cell_stepping.cpp``).

Each is built once per machine and source by ``torch.utils.cpp_extension.load`` with the
C++ compiler it finds (g++ here) and ninja from PyPI, and cached under
``TORCH_EXTENSIONS_DIR`` (by default ``~/.cache/torch_extensions``). Where it cannot be
built, :meth:`NativeExtension.module` raises :class:`NativeUnavailable` with the reason,
after one warning naming what runs instead (the Python code, the same values, slower).
"""

from __future__ import annotations

import os
import sys
import threading
import warnings
from pathlib import Path


class NativeUnavailable(RuntimeError):
    """A C++ extension could not be compiled or loaded here (the message says why)."""


def _ninja_on_path() -> None:
    """torch's cpp_extension runs ``ninja`` from PATH: add the pip package's binary where the venv is not active."""
    try:
        import ninja
    except ImportError:
        return
    bin_dir = getattr(ninja, "BIN_DIR", None)
    if bin_dir and bin_dir not in os.environ.get("PATH", "").split(os.pathsep):
        os.environ["PATH"] = bin_dir + os.pathsep + os.environ.get("PATH", "")


class NativeExtension:
    """One C++ source compiled on first use and loaded once per process.

    Args:
        name: the extension's module name, and its build folder's under TORCH_EXTENSIONS_DIR.
        source: the ``.cpp`` file.
        what: what it is, in words (the compile line and the failure say it).
        fallback: what runs where it cannot be built, in words (the warning says it).
        load_options: a function returning further keyword arguments of ``cpp_extension.load``
            (include folders, libraries), called at the first build.
    """

    def __init__(self, name: str, source: Path, what: str, fallback: str, load_options=None) -> None:
        self.name, self.source, self.what, self.fallback = name, Path(source), what, fallback
        self.load_options = load_options or dict
        self._lock = threading.Lock()
        self._module = None
        self._failure: str | None = None

    def module(self):
        """The compiled extension (built once per machine and source, then loaded from the cache)."""
        with self._lock:
            if self._module is not None:
                return self._module
            if self._failure is not None:
                raise NativeUnavailable(self._failure)
            try:
                from torch.utils.cpp_extension import load

                _ninja_on_path()
                self._say_if_building()
                self._module = load(name=self.name, sources=[str(self.source)], verbose=False,
                                    **{"extra_cflags": ["-O2"], **self.load_options()})
            except Exception as error:  # a missing compiler, ninja or library, a failed build: say which, once
                last_line = str(error).strip().splitlines()[-1] if str(error).strip() else ""
                self._failure = (f"{self.what} ({self.source.name}) could not be built or loaded: "
                                 f"{type(error).__name__}: {last_line}")
                warnings.warn(f"{self._failure}; {self.fallback}", stacklevel=3)
                raise NativeUnavailable(self._failure) from error
            return self._module

    def _say_if_building(self) -> None:
        """A line on stderr when the extension is about to be compiled (the first use on a machine, or a new
        source), so that the pause is not taken for a hang."""
        try:  # torch's own build folder (a private helper of the pinned torch); no line where it is not there
            from torch.utils.cpp_extension import _get_build_directory

            built = Path(_get_build_directory(self.name, False)) / f"{self.name}.so"
            stale = not built.exists() or built.stat().st_mtime < self.source.stat().st_mtime
        except (ImportError, OSError, RuntimeError):
            return
        if stale:
            print(f"rus_coach: compiling {self.what} ({self.source.name}) once for this machine, under a minute",
                  file=sys.stderr, flush=True)
