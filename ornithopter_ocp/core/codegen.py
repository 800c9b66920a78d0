"""Compile small CasADi Functions to C with gcc, cached on disk, verified before use.

Only small Functions are compiled (the vehicle's ``flow`` and its Jacobian): compiling a whole NLP
produces megabytes of C and minutes of gcc. Measured on this project's 2-core machine for the
reference vehicle's ``flow`` + Jacobian (1 MB of C): ``-O0`` compiles in about 1.5 s and evaluates in
about 38 us, ``-O1`` takes 15-20 s and evaluates in about 19 us, ``-O2`` about 21 s for the same speed.
So a missing library is built at ``-O0`` at once and, unless ``ORNITHOPTER_OCP_BACKGROUND_COMPILE=0``,
an ``-O1`` build is started in the background for later runs (it replaces the ``-O0`` one in the cache
when it is done), at the lowest CPU priority. No build outlives its command: one still running at exit is
cancelled with a message (:data:`BACKGROUND`), and ``ornithopter-ocp compile`` (``ORNITHOPTER_OCP_COMPILE=optimised``)
builds the optimised libraries in the foreground instead. Temp files of interrupted builds are removed (at once,
or by the next run when they are an hour old). The CasADi virtual machine is the fallback when no compiler
works. (Measured later, on a slower day of the same machine, for the 2 MB ``flow`` + Jacobian of the
paper vehicle: ``-O0`` 6 s, ``-O1`` 43 s, of which register allocation 37 s; the Jacobian evaluates in
128 us at ``-O0`` against 37 us at ``-O1``.)

Cache (``$ORNITHOPTER_OCP_CACHE``, else ``$XDG_CACHE_HOME/ornithopter-ocp``, else
``~/.cache/ornithopter-ocp``): the file name holds a hash of the serialised Function, the CasADi
version and the compiler flags, so a changed model never loads a stale library. Every library has
a ``.sha256`` sidecar written after the compile; a library whose checksum does not match (truncated,
swapped, edited) is rebuilt with a message. A library whose content this process did not build is first loaded
in a child process (a damaged one crashes the child, not the run, and is rebuilt); the ``.loaded`` marker keeps
the checksum that loaded, so this is done once per content. A loaded library is compared with the original
Function at a test point before it is used. Files are written atomically with mode 0644; a
read-only cache falls back to a temporary folder with a warning. A library is checked and built holding its lock
file (``.<stem>.lock``, ``fcntl.flock``): two processes that need the same library build it once, the second
waits and loads it, and no process removes a library another is writing.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np

from .background import BACKGROUND, BackgroundBuilds, background_build, clean_stale, stop_group  # noqa: F401
from .interrupts import interruptible
from .io import atomic_write_text, file_lock

__all__ = ["CompiledFunction", "compile_function", "compile_flow", "cache_dir", "function_key", "BACKGROUND",
           "BackgroundBuilds"]

_FLAGS = ("-O2", "-fPIC", "-shared")
_FAST = "-O0"  # the immediate build of a large Function
_BEST = "-O1"  # the background build
_LARGE = 200_000  # bytes of C above which the immediate build uses -O0
_EXT_OPTS = {"enable_forward": False, "enable_reverse": False, "jac_penalty": 0}


def cache_dir() -> Path:
    """Cache folder: ``$ORNITHOPTER_OCP_CACHE``, ``$XDG_CACHE_HOME/ornithopter-ocp`` or ``~/.cache/ornithopter-ocp``."""
    env = os.environ.get("ORNITHOPTER_OCP_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "ornithopter-ocp"


def _stderr(msg: str) -> None:
    print(f"ornithopter-ocp: {msg}", file=sys.stderr, flush=True)


@dataclass(frozen=True)
class CompiledFunction:
    """A Function and how it was obtained."""

    function: ca.Function  #: compiled (``casadi.external``) or, on failure, the original
    compiled: bool  #: True when ``function`` is the compiled library
    cached: bool  #: True when the library came from the cache (no compile this run)
    compile_time_s: float  #: gcc wall time of this run (0 when cached)
    message: str  #: what happened
    flags: tuple = ()  #: compiler flags of the library in use


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _writable(folder: Path, log: Callable[[str], None]) -> Path:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=folder, prefix=".probe", delete=True)
        probe.close()
        return folder
    except OSError as exc:
        fallback = Path(tempfile.gettempdir()) / f"ornithopter-ocp-{os.getuid()}"
        fallback.mkdir(parents=True, exist_ok=True)
        log(f"warning: compile cache {folder} is not writable ({exc.strerror}); using {fallback}")
        return fallback


_CHILD_LOAD = ("import sys, casadi as ca; f = ca.external(sys.argv[1], sys.argv[2]); "
               "f.call([ca.DM.ones(f.sparsity_in(i)) for i in range(f.n_in())])")  # loaded and called


def _loads_in_a_child(name: str, lib: Path) -> bool:
    """Load the library in a child process: a damaged one (a Bus error, a bad ELF) crashes the child, not us."""
    try:
        proc = subprocess.run([sys.executable, "-c", _CHILD_LOAD, name, str(lib)], capture_output=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired):  # no child could run: trust the checksum, as before this check
        return True
    return proc.returncode == 0


def _verified(lib: Path, log, name: str | None = None) -> bool:
    """The library exists, matches its checksum sidecar and (once per content: the ``.loaded`` marker holds the
    checksum it was loaded with) loads in a child process; otherwise the files are removed."""
    side, marker = lib.with_suffix(".sha256"), lib.with_suffix(".loaded")
    if not lib.exists():
        return False
    try:
        digest = _sha256(lib)
        ok = side.exists() and side.read_text().split()[0] == digest
    except (OSError, IndexError):
        ok, digest = False, ""
    why = "does not match its checksum (truncated or replaced)"
    if ok and name is not None:
        try:
            known = marker.read_text().strip() == digest
        except OSError:
            known = False
        if not known:
            ok = _loads_in_a_child(name, lib)
            why = "does not load (damaged)"
            if ok:
                try:
                    marker.write_text(digest + "\n")
                except OSError:
                    pass
    if not ok:
        log(f"compiled library {lib} {why}: rebuilding it")
        for f in (lib, side, marker):
            try:
                f.unlink()
            except OSError:
                pass
    return ok


def _probe_agrees(fn: ca.Function, ext: ca.Function) -> bool:
    """Evaluate both at a reproducible test point: a wrong library gives other numbers (or NaN)."""
    rng = np.random.default_rng(12345)
    args = [rng.uniform(0.1, 1.0, fn.sparsity_in(i).shape) for i in range(fn.n_in())]
    try:
        with interruptible():  # a Ctrl-C here is an interrupt, not a disagreement (which would delete the library)
            a = [np.asarray(v, float) for v in fn(*args)] if fn.n_out() > 1 else [np.asarray(fn(*args), float)]
            b = [np.asarray(v, float) for v in ext(*args)] if ext.n_out() > 1 else [np.asarray(ext(*args), float)]
    except RuntimeError:
        return False
    return all(x.shape == y.shape and np.allclose(x, y, rtol=1e-9, atol=1e-12, equal_nan=True) for x, y in zip(a, b))


def _generate(fn: ca.Function, folder: Path, stem: str, derivatives: bool) -> Path:
    src = f"{stem}.c"
    gen = ca.CodeGenerator(src, {"with_header": False})
    gen.add(fn)
    if derivatives:
        gen.add(fn.jacobian())
    gen.generate(str(folder) + os.sep)
    return folder / src


def _compile(compiler: str, flags, src: Path, lib: Path) -> tuple[bool, str]:
    fd, tmp = tempfile.mkstemp(prefix=f".{lib.name}.", suffix=".tmp", dir=lib.parent)
    os.close(fd)
    fd, side_tmp = tempfile.mkstemp(prefix=f".{lib.name}.sha256.", suffix=".tmp", dir=lib.parent)
    os.close(fd)
    try:
        proc = subprocess.run([compiler, *flags, str(src), "-o", tmp, "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            return False, proc.stderr.strip()[:300]
        os.chmod(tmp, 0o644)
        Path(side_tmp).write_text(f"{_sha256(Path(tmp))}  {lib.name}\n")
        os.chmod(side_tmp, 0o644)
        # the sidecar first, then the library: a reader never sees a library without its checksum (a sidecar
        # without a library is ignored)
        os.replace(side_tmp, lib.with_suffix(".sha256"))
        os.replace(tmp, lib)
    finally:  # an interrupted or failed build leaves no temp file behind
        Path(tmp).unlink(missing_ok=True)
        Path(side_tmp).unlink(missing_ok=True)
    return True, ""


def function_key(fn: ca.Function) -> str:
    """A content key of a Function: take it right after the Function is created (its serialisation also
    holds the derivatives CasADi has cached on it since, so later keys of the same Function differ)."""
    return hashlib.sha256(fn.serialize().encode()).hexdigest()


def compile_function(fn: ca.Function, *, directory: str | Path | None = None, compiler: str = "gcc",
                     flags: tuple[str, ...] = _FLAGS, derivatives: bool = False,
                     log: Callable[[str], None] | None = _stderr, background: bool | None = None,
                     key: str | None = None) -> CompiledFunction:
    """Compile ``fn`` to a shared library (or load it from the cache, verified).

    Parameters
    ----------
    fn : casadi.Function
        A small SX Function.
    directory : path, optional
        Cache folder (default :func:`cache_dir`).
    compiler : str
        C compiler executable.
    flags : tuple of str
        Compiler flags of the best build (the optimisation level is chosen as described in the module
        docstring for large Functions).
    derivatives : bool
        Also compile its Jacobian (``jac_<name>``), which CasADi then uses for every derivative of the
        loaded Function (as in an NLP built on it).
    log : callable, optional
        Where the "compiling (once, about N s)" and cache messages go (stderr by default; None: silent).
    background : bool, optional
        Start the optimised build in the background after a fast one (default: unless the environment
        sets ``ORNITHOPTER_OCP_BACKGROUND_COMPILE=0``).
    key : str, optional
        :func:`function_key` of ``fn`` taken when it was created (default: taken now).

    Returns
    -------
    CompiledFunction
        Falls back to the uncompiled Function (``compiled=False``) when no compiler is available or the
        compile fails; the reason is in ``message``.
    """
    say = log or (lambda _msg: None)
    folder = _writable(Path(directory) if directory is not None else cache_dir(), say)
    clean_stale(folder)
    optimised = os.environ.get("ORNITHOPTER_OCP_COMPILE", "") == "optimised"  # `ornithopter-ocp compile`
    if background is None:
        background = os.environ.get("ORNITHOPTER_OCP_BACKGROUND_COMPILE", "1") != "0" and not optimised
    base_flags = tuple(f for f in flags if not f.startswith("-O"))
    opt = next((f for f in flags if f.startswith("-O")), "-O2")
    tag = " ".join((compiler, *base_flags, ca.__version__, "derivatives" if derivatives else ""))
    content = key if key is not None else function_key(fn)
    key = hashlib.sha256(content.encode() + tag.encode()).hexdigest()[:20]
    stem = f"{fn.name()}_{key}"
    ext_opts = _EXT_OPTS if derivatives else {}
    best_level = _BEST if derivatives else opt
    if not derivatives and fn.n_instructions() > 20_000:
        best_level = _BEST
    locks = ExitStack()
    try:  # one build of a library at a time: a second process waits here, then loads the first one's library
        locks.enter_context(file_lock(folder / f".{stem}.lock"))
    except OSError:  # no lock file can be made: build without (the renames still keep every file whole)
        pass
    with locks:
        levels = (best_level,) if optimised else (best_level, _FAST)  # `compile` replaces an -O0 build
        cached = _load_cached(fn, folder, stem, levels, ext_opts, base_flags, say)
        if cached is not None:
            return cached
        if shutil.which(compiler) is None:
            return CompiledFunction(fn, False, False, 0.0, f"no compiler {compiler!r}: using the CasADi VM")
        return _build(fn, folder, stem, compiler, base_flags, best_level, derivatives=derivatives,
                      optimised=optimised, background=background, ext_opts=ext_opts, say=say)


def _load_cached(fn, folder: Path, stem: str, levels, ext_opts, base_flags, say) -> CompiledFunction | None:
    """The first verified library of these levels that agrees with ``fn`` (bad ones are removed), else None."""
    for level in levels:
        lib = folder / f"{stem}{level}.so"
        if _verified(lib, say, fn.name()):
            ext = ca.external(fn.name(), str(lib), ext_opts)
            if _probe_agrees(fn, ext):
                return CompiledFunction(ext, True, True, 0.0, f"loaded {lib}", (*base_flags, level))
            say(f"compiled library {lib} disagrees with the model (another model's library?): rebuilding it")
            lib.unlink(missing_ok=True)
            lib.with_suffix(".sha256").unlink(missing_ok=True)
    return None


def _build(fn, folder: Path, stem: str, compiler: str, base_flags, best_level: str, *, derivatives: bool,
           optimised: bool, background: bool, ext_opts, say) -> CompiledFunction:
    """Generate the C, compile it (``-O0`` first for a large Function, the best level in the background), load and
    check the library (the CasADi VM when any step fails)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        src = _generate(fn, Path(tmp), stem, derivatives)
        large = src.stat().st_size > _LARGE
        level = _FAST if large and best_level != _FAST and not optimised else best_level
        estimate = max(1, round(src.stat().st_size / (700_000 if level == _FAST else 60_000)))
        say(f"compiling {fn.name()} to C (once, about {estimate} s at {level})")
        lib = folder / f"{stem}{level}.so"
        ok, err = _compile(compiler, (*base_flags, level), src, lib)
        if ok and level != best_level and background:
            keep = folder / f"{stem}.{os.getpid()}.bg.c"  # one per process: concurrent runs do not collide
            shutil.copy(src, keep)
            background_build(compiler, (*base_flags, best_level), keep, folder / f"{stem}{best_level}.so",
                        folder / f".{stem}.lock")
    dt = time.perf_counter() - t0
    if not ok:
        return CompiledFunction(fn, False, False, dt, f"compile failed ({err}): using the CasADi VM")
    ext = ca.external(fn.name(), str(lib), ext_opts)
    if not _probe_agrees(fn, ext):
        return CompiledFunction(fn, False, False, dt, f"compiled {lib} disagrees with the model: using the CasADi VM")
    try:  # built and loaded here: later runs need no child-process check of it
        atomic_write_text(lib.with_suffix(".loaded"), _sha256(lib) + "\n")
    except OSError:
        pass
    return CompiledFunction(ext, True, False, dt, f"compiled {lib} in {dt:.1f} s", (*base_flags, level))


def compile_flow(flow: ca.Function, *, key: str | None = None, background: bool | None = None) -> CompiledFunction:
    """The vehicle's ``flow`` with its Jacobian, compiled (see :func:`compile_function`)."""
    return compile_function(flow, derivatives=True, key=key, background=background)
