"""How the exact engine's kernels are compiled: one decorator for kernels, one for entry points.

Every kernel is ``numba.njit(nogil=True, error_model="numpy")``, internal kernels without
reference counting (:func:`jit`):

* ``nogil``: the batch drivers release the GIL, so :mod:`eomopt.exact.parallel` runs
  them on several threads (no numba ``parallel=True``: its parfor passes cost compile
  time, and its default threading layer aborts on concurrent launches from several
  Python threads, which sweeps and dask workers do).
* ``error_model="numpy"``: a division by zero gives inf/NaN instead of raising, so the
  kernels need no exception paths; every result is checked anyway.

Compiling an entry point takes tens of seconds (numba's type inference and LLVM's
optimisation of the kernels it reaches), far too long for each CLI invocation, so the
*entry points* (decorated with :func:`entry`) are cached on disk, and whatever compiles
says so first: one line on the ``eomopt.progress`` logger (shown by the command line by
default) naming the entry point and its expected compile time.

The cache stamp. numba's own stamp is the modification time of the entry point's source
file only, so a change in a kernel in another module would silently reuse stale machine
code, while any edit of that file (a wrapper's docstring) recompiles. The stamp of each
entry point is therefore replaced by :func:`kernel_digest`: a sha256 over the bytecode,
names and constants (docstrings, comments and line numbers dropped) of every kernel the
entry point reaches through its globals, the values of the module constants they read
(these are frozen into the machine code), their compile options and the numba version. A changed kernel recompiles; an edited wrapper,
docstring or comment does not.

Every cache file read back is verified before use (:class:`VerifiedCacheFile`): index
and data files carry a sha256 of their payload, and anything that does not verify or
load (truncated, damaged, written by another version) is logged as a warning, compiled
afresh and written again, never used.

Answers before the compile (:func:`runner`). When an entry point is neither compiled in
this process nor in the disk cache, a small piece of work (at most the entry point's
``interpret`` budget of cases per process, e.g. the one problem of a first ``eomopt
solve``) is answered by its *interpreted twin* instead: the same kernels' Python
functions run by the interpreter (:func:`interpreted`), i.e. the same algorithm and the
same float operations, milliseconds per case instead of a minute of compile. Work beyond
the budget compiles (announced as above) and is cached for later processes. A twin
that raises (Python floats raise on a division by zero where the compiled code gives
inf) hands its work to the compiled code.

Where the cache lives is numba's choice: next to the sources when they are writable,
else ``NUMBA_CACHE_DIR`` or the user-wide cache directory (``~/.cache/numba``), so a
read-only install works; when no directory is writable, or numba's cache internals are
not the expected ones, or ``EOMOPT_NUMBA_CACHE=0`` is set, the entry points are compiled
in each process instead. Internal kernels are never cached themselves (their code is
linked into the entry points).
"""

from __future__ import annotations

import hashlib
import logging
import os
import pickle
import re
import threading
import types as pytypes
import warnings

import numba
import numpy as np
from numba.core import types

log = logging.getLogger(__name__)
#: The command line shows this logger's INFO lines by default (eomopt.cli.main).
notice = logging.getLogger("eomopt.progress")

_OPTIONS = dict(nogil=True, error_model="numpy")

#: Every kernel and entry point, by its Python function (the stamp walks these).
_KERNELS: dict[object, object] = {}


def _register(func, disp):
    _KERNELS[func] = disp


def _one_signature(disp):
    """Type calls from other kernels without literal values: one compiled version per kernel.

    numba compiles a kernel called from compiled code once per combination of *literal*
    arguments (row offsets such as ``W_X``, flags such as ``True``), and every kernel it
    calls again: that multiplied the engine's compile time (lstsq_small was compiled four
    times, solve_cases twice, once more for solve_one_packed's ``(0, 1)``). The offsets
    are plain integers to the code, so typing them as int64 changes no result.
    """
    template = disp.get_call_template

    def get_call_template(args, kws):
        return template(tuple(types.unliteral(a) for a in args), {k: types.unliteral(v) for k, v in kws.items()})

    disp.get_call_template = get_call_template
    return disp


def jit(func=None, *, allocates=False):
    """Decorate an internal kernel (compiled on first use, never cached by itself).

    Internal kernels are compiled without numba's reference counting (``_nrt=False``) unless
    they allocate (``allocates=True``, e.g. the work arrays): the counts numba otherwise puts
    on every array argument of a call that LLVM does not inline are atomic operations, a
    fifth of the l2 batch's time. The entry points, which own every array, keep it.
    """
    if func is None:
        return lambda f: jit(f, allocates=allocates)
    disp = _one_signature(numba.njit(cache=False, _nrt=allocates, **_OPTIONS)(func))
    _register(func, disp)
    return disp


def _code_text(code, doc=None) -> str:
    """What a code object computes: its bytecode, names and constants (docstring and line numbers left out).

    Comments never reach the bytecode; line numbers live in a separate table; the
    docstring is the first constant, dropped here. Nested code objects are recursed.
    """
    consts = list(code.co_consts)
    if doc is not None and consts and consts[0] == doc:
        consts = consts[1:]
    parts = [code.co_code.hex(), repr(code.co_names), repr(code.co_varnames), repr(code.co_freevars),
             str(code.co_argcount), str(code.co_kwonlyargcount), str(code.co_flags)]
    for c in consts:
        parts.append(_code_text(c) if hasattr(c, "co_code") else repr(c))
    return "\n".join(parts)


def _names(code) -> set[str]:
    """Global names a code object (and the code objects nested in it) may read."""
    names = set(code.co_names)
    for const in code.co_consts:
        if hasattr(const, "co_names"):
            names |= _names(const)
    return names


def _constant(value) -> str | None:
    """A stable text of a module constant the kernels may read, None for anything else."""
    if isinstance(value, (bool, int, float, complex, str, bytes, np.number)):
        return repr(value)
    if isinstance(value, np.ndarray):
        return f"ndarray {value.dtype} {value.shape} {hashlib.sha256(np.ascontiguousarray(value).tobytes()).hexdigest()}"
    if isinstance(value, tuple):
        parts = [_constant(v) for v in value]
        return None if any(p is None for p in parts) else "(" + ",".join(parts) + ")"
    return None


def reached_kernels(func) -> list[str]:
    """Qualified names of ``func`` and every kernel it reaches through its globals, sorted."""
    return sorted(f"{f.__module__}.{f.__qualname__}" for f in _closure(func))


def _closure(func) -> list:
    seen, todo = {func: None}, [func]
    while todo:
        f = todo.pop()
        for name in _names(f.__code__):
            target = getattr(f.__globals__.get(name), "py_func", None)
            if target in _KERNELS and target not in seen:
                seen[target] = None
                todo.append(target)
    return list(seen)


def kernel_digest(func) -> bytes:
    """sha256 of the kernels ``func`` reaches, their compile options, the constants they read and the numba
    version."""
    h = hashlib.sha256(f"numba {numba.__version__}".encode())
    for f in sorted(_closure(func), key=lambda f: (f.__module__, f.__qualname__)):
        h.update(f"\0{f.__module__}.{f.__qualname__}\0".encode())
        h.update(_code_text(f.__code__, f.__doc__).encode())
        h.update(repr(f.__defaults__).encode())
        # how it is compiled (nogil, error model, reference counting): the machine code depends on it
        h.update(repr(sorted((k, repr(v)) for k, v in _KERNELS[f].targetoptions.items() if k != "cache")).encode())
        for name in sorted(_names(f.__code__)):
            text = _constant(f.__globals__.get(name)) if name in f.__globals__ else None
            if text is not None:
                h.update(f"\0{name}={text}".encode())
    return h.digest()


def caching_enabled() -> bool:
    """Whether entry points may use numba's on-disk cache (``EOMOPT_NUMBA_CACHE=0`` disables it)."""
    return os.environ.get("EOMOPT_NUMBA_CACHE", "1").strip().lower() not in ("0", "false", "no", "off")


class DamagedCache(Exception):
    """A cache file that does not verify (its digest, its format or its unpickling)."""


_MAGIC = b"eomopt-numba-cache 1\n"


def _seal(payload: bytes) -> bytes:
    return _MAGIC + hashlib.sha256(payload).digest() + payload


def _unseal(raw: bytes, path: str) -> bytes:
    head = len(_MAGIC) + 32
    if not raw.startswith(_MAGIC) or len(raw) < head:
        raise DamagedCache(f"{path}: not an eomopt cache file")
    payload = raw[head:]
    if hashlib.sha256(payload).digest() != raw[len(_MAGIC):head]:
        raise DamagedCache(f"{path}: digest mismatch ({len(raw)} bytes, truncated or damaged)")
    return payload


def _load_verified(payload: bytes, path: str):
    try:
        return pickle.loads(payload)
    except Exception as exc:  # a verified payload that still does not load: another numba
        raise DamagedCache(f"{path}: {type(exc).__name__}: {exc}") from None


try:
    from numba.core.caching import IndexDataCacheFile as _Base
except ImportError:  # numba moved its cache internals: entry points compile in process
    _Base = None

if _Base is not None:
    class VerifiedCacheFile(_Base):
        """numba's index + data cache files, sealed with a sha256 and verified on every read.

        The stamp (:func:`kernel_digest`) is computed at the first read or write, when every
        kernel module has been imported.
        """

        def __init__(self, base, func):
            self.__dict__.update({k: v for k, v in base.__dict__.items() if k != "_source_stamp"})
            self._func = func
            self._stamp = None
            # numba names the files after the entry's line number: an edit above it would
            # orphan the cache, so the name is the module and function only
            m = re.fullmatch(r"(.*)-\d+(\.py\d+.*)\.nbi", self._index_name)
            if m:
                stem = f"{m[1]}-eomopt{m[2]}"
                self._index_name = stem + ".nbi"
                self._index_path = os.path.join(self._cache_path, self._index_name)
                self._data_name_pattern = stem + ".{number:d}.nbc"

        @property
        def _source_stamp(self):
            if self._stamp is None:
                self._stamp = kernel_digest(self._func)
            return self._stamp

        def _damaged(self, exc) -> None:
            log.warning("numba cache of %s does not verify (%s): compiling it afresh", self._func.__name__, exc)
            notice.warning("the exact engine's cache was damaged and is being rebuilt")

        def load(self, key):
            try:
                return super().load(key)
            except DamagedCache as exc:
                self._damaged(exc)
                return None

        def save(self, key, data):
            try:
                overloads = self._load_index()
            except DamagedCache:
                overloads = {}
            name = overloads.get(key) or self._data_name(1 + len(set(overloads.values())))
            self._save_data(name, data)  # data first: an index never points to a missing file
            overloads[key] = name
            self._save_index(overloads)

        def _load_index(self):
            try:
                with open(self._index_path, "rb") as f:
                    raw = f.read()
            except FileNotFoundError:
                return {}
            version = _load_verified(_unseal(raw, self._index_path), self._index_path)
            if not (isinstance(version, tuple) and len(version) == 3 and version[0] == self._version):
                return {}  # another numba's (or an old unsealed) index: stale, rewritten on save
            _, stamp, overloads = version
            return overloads if stamp == self._source_stamp and isinstance(overloads, dict) else {}

        def _save_index(self, overloads):
            with self._open_for_write(self._index_path) as f:
                f.write(_seal(self._dump((self._version, self._source_stamp, overloads))))

        def _load_data(self, name):
            path = self._data_path(name)
            with open(path, "rb") as f:
                raw = f.read()
            return _load_verified(_unseal(raw, path), path)

        def _save_data(self, name, data):
            with self._open_for_write(self._data_path(name)) as f:
                f.write(_seal(self._dump(data)))
else:
    VerifiedCacheFile = None


_DEPTH = threading.local()
_TWINS: dict[object, object] = {}
_TWIN_LOCK = threading.Lock()


def interpreted(disp):
    """The interpreted twin of a kernel or entry point: its Python function, with every kernel
    it calls replaced by that kernel's twin (recursively), so nothing is compiled."""
    func = getattr(disp, "py_func", disp)
    with _TWIN_LOCK:
        return _twin(func)


def _twin(func):
    if func in _TWINS:
        return _TWINS[func]
    env = dict(func.__globals__)
    twin = pytypes.FunctionType(func.__code__, env, func.__name__, func.__defaults__, func.__closure__)
    twin.__doc__, twin.__qualname__ = func.__doc__, func.__qualname__
    _TWINS[func] = twin
    for name in _names(func.__code__):
        target = getattr(env.get(name), "py_func", None)
        if target in _KERNELS:
            env[name] = _twin(target)
    return twin


def _ready(disp, args) -> bool:
    """Whether ``disp(*args)`` runs without compiling: compiled in this process, or loaded now from
    the disk cache (without the compile notice)."""
    try:
        sig = tuple(disp.typeof_pyval(a) for a in args)
    except Exception:  # an argument numba cannot type: let the call itself say so
        return True
    if sig in disp.overloads:
        return True
    load = getattr(disp, "_eomopt_load", None)
    if load is None:
        return False
    from numba.core.compiler_lock import global_compiler_lock

    with global_compiler_lock:
        if sig in disp.overloads:
            return True
        try:
            # the index first: loading initialises numba's target context (seconds), wasted
            # when nothing is cached
            if not disp._cache._cache_file._load_index():
                return False
            cres = load(sig, disp.targetctx)
        except Exception:  # the compile path reports a damaged cache
            return False
        if cres is None:
            return False
        disp._cache_hits[sig] += 1
        if not cres.objectmode:
            disp.targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
        disp.add_overload(cres)
    return True


#: Cases each entry point has answered interpreted in this process ({Python function: count}).
_INTERPRETED: dict[object, int] = {}


def compiled_only(*disps) -> None:
    """From now on in this process, run these entry points compiled, never interpreted (for
    benchmarks, which time the machine code): their interpret budgets count as spent."""
    for disp in disps:
        _INTERPRETED[disp.py_func] = getattr(disp, "_eomopt_interpret", 0)


def runner(disp, n: int, args: tuple):
    """What should run ``n`` cases of entry point ``disp`` called with ``args`` now.

    The dispatcher itself when its machine code is in memory or in the disk cache, or when
    the work is beyond what the entry point's ``interpret`` budget still allows in this
    process (then it compiles, announced); otherwise a function running the interpreted
    twin (module docstring), which hands the work to the dispatcher if the twin raises.
    """
    func = getattr(disp, "py_func", None)
    if func is None or getattr(disp, "_eomopt_ready", False):
        return disp
    budget = getattr(disp, "_eomopt_interpret", 0)
    used = _INTERPRETED.get(func, 0)
    if n > budget - used:
        return disp
    if _ready(disp, args):
        disp._eomopt_ready = True  # machine code in memory from now on: no more look-ups
        return disp
    _INTERPRETED[func] = used + n
    twin = interpreted(disp)

    def run(*call_args):
        try:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return twin(*call_args)
        except Exception as exc:  # Python float semantics (ZeroDivisionError, math domain): compile
            log.info("interpreted %s raised %s: %s; running it compiled", func.__name__, type(exc).__name__, exc)
            return disp(*call_args)

    log.debug("%s: %d case(s) answered by the interpreted kernels (nothing compiled)", func.__name__, n)
    return run



def _announce(disp, func, about: str, cached: bool) -> None:
    """Wrap the dispatcher's compile and cache look-up: the outermost miss says that a compile starts.

    An entry point compiled inside another's compile (solve_one_packed calls solve_cases) is
    part of the announced compile and says nothing more.
    """
    cache, load, compile_ = disp._cache, disp._cache.load_overload, disp.compile

    def compile(sig):
        _DEPTH.n = getattr(_DEPTH, "n", 0) + 1
        try:
            return compile_(sig)
        finally:
            _DEPTH.n -= 1

    def load_overload(sig, target_context):
        try:
            data = load(sig, target_context)
        except Exception as exc:  # verified files that numba still cannot rebuild
            log.warning("numba cache of %s could not be rebuilt (%s): compiling it afresh", func.__name__, exc)
            data = None
        if data is None and getattr(_DEPTH, "n", 0) <= 1:
            where = "then cached on disk" if cached else "not cached: no writable cache directory"
            notice.info("compiling the exact engine's %s (once, about %s on 2 cores; %s)", func.__name__, about, where)
        return data

    disp.compile = compile
    cache.load_overload = load_overload


def entry(func=None, *, about: str = "a minute", interpret: int = 0):
    """Decorate an entry point: cached on disk, stamped and verified (module docstring).

    Args:
        about: the expected compile time, for the line that announces a compile.
        interpret: cases per process that :func:`runner` answers by the interpreted twin
            while the entry point is not compiled (0: always compile).
    """
    if func is None:
        return lambda f: entry(f, about=about, interpret=interpret)
    disp, cached = None, False
    if caching_enabled() and VerifiedCacheFile is not None:
        try:
            disp = numba.njit(cache=True, **_OPTIONS)(func)
            disp._cache._cache_file = VerifiedCacheFile(disp._cache._cache_file, func)
            cached = True
        except Exception as exc:  # no writable cache directory, or other numba internals
            log.info("numba cache unavailable for %s (%s); compiling in process", func.__name__, exc)
            disp = None
    if disp is None:
        disp = numba.njit(cache=False, **_OPTIONS)(func)
    _register(func, _one_signature(disp))
    disp._eomopt_interpret = int(interpret)
    disp._eomopt_load = disp._cache.load_overload if cached else None
    _announce(disp, func, about, cached)
    return disp
