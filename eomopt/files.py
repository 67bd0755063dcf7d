"""Reading and writing files: bounded readers of input files, checked atomic writers.

Every input file eomopt reads (problem files, OpenSim models, sweep specs) goes through
:func:`input_file_problem` and :func:`read_input_bytes` / :func:`read_toml`: a path that
is not a regular file is named for what it is (a directory, a symbolic link loop, ...),
and the reader refuses, before parsing, a file larger than :data:`MAX_INPUT_BYTES` and
a TOML document nested deeper than :data:`MAX_TOML_DEPTH` (Python's TOML parser is
recursive: 5000 nested arrays were a ``RecursionError``).

The writers are shared by every command, report and checkpoint.

Low in the stack (it imports only pandas, lazily): the analyses write their checkpoints
and tables through it without importing ``report``.

What every writer here guarantees:

* only **regular files** are written. A path that exists as anything else (a directory,
  ``/dev/null``, ``/dev/full``, a FIFO, a socket) is refused with an
  :class:`~eomopt.errors.OutputError`, and is never replaced: the new content goes to a
  temporary file in the same folder that is renamed over the target, and the rename
  happens only onto a regular file or onto nothing. A symbolic link is followed: its
  target is written, the link stays;
* a write is **atomic**: readers see the old file or the new one, never half of one; a
  failure (disk full, a file-size limit, a read-only file system, ...) leaves the old file
  (or none) and no temporary file, and becomes one ``OutputError`` naming the file and the
  operating system's reason;
* :func:`check_output_file` and :func:`check_output_dir` test a path *before* any work
  (the CLI calls them on every output path it is given): the path's nearest existing
  ancestor must be a directory in which a file can really be created. The check creates
  and deletes a probe file instead of asking ``os.access``, which says "yes" to root on a
  read-only mount.

Floats in CSV files are written with ``precision`` significant digits: 17 (the default,
``%.17g``) round-trips every double, so equal inputs give byte-identical files and a
resumed sweep equals an uninterrupted one; the committed reports are written inside
``with float_precision(REPORT_PRECISION)`` (10 digits) so that last-bit differences
between machines do not change their bytes. The checkpoints (.npz) always keep every bit.
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import io
import os
import stat
import tempfile
from pathlib import Path

from eomopt.errors import OutputError

#: Significant digits of floats in sweep outputs, checkpoints and solve / search tables (round trip).
FULL_PRECISION = 17
#: Significant digits of floats in the CSV files of ``reports/`` (byte-stable across machines).
REPORT_PRECISION = 10

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket"))


#: Largest input file read (problem file, OpenSim model, sweep spec), bytes (16 MiB; the bundled ones are < 100 kB).
MAX_INPUT_BYTES = 16 * 1024 * 1024
#: Deepest nesting of arrays and inline tables in a TOML input (a problem file needs 3).
MAX_TOML_DEPTH = 32


class InputFileError(ValueError):
    """An input file cannot be read as asked (not a regular file, too large, too deeply nested, not UTF-8).

    The callers turn it into the error of their kind (ProblemError, SweepSpecError) naming the file.
    """


def input_file_problem(path) -> str | None:
    """Why ``path`` cannot be read as an input file, or None if it is a regular file.

    Returns ``"not found"`` for a missing path (a dangling link included), ``"it is a
    symbolic link loop"`` for one, ``"it is a directory, not a file"`` and so on.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "not found"
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "it is a symbolic link loop, not a file"
        if exc.errno == errno.ENOTDIR:
            return "not found (a parent of it is not a directory)"
        return f"cannot use it: {_reason(exc)}"
    if stat.S_ISREG(st.st_mode):
        return None
    return f"it is {_kind(st.st_mode)}, not a file"


def read_input_bytes(path, *, limit: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of an input file, refused above ``limit`` bytes (checked before and while reading).

    Raises:
        InputFileError: not a regular file, or larger than the limit.
        OSError: the operating system refused the read.
    """
    problem = input_file_problem(path)
    if problem is not None:
        raise InputFileError(problem)
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        data = fh.read(limit + 1) if size <= limit else b""
    if size > limit or len(data) > limit:
        raise InputFileError(f"the file has {max(size, len(data)):,} bytes, more than the {limit:,} an input file "
                             "may have")
    return data


_TOML_TOKENS = None


def toml_depth(text: str, *, limit: int = MAX_TOML_DEPTH) -> int:
    """Deepest nesting of ``[ ]`` and ``{ }`` in a TOML document, outside strings and comments.

    Stops (and returns) as soon as the depth exceeds ``limit``. Table headers count too
    (``[[a]]`` is 2). A malformed document may be measured loosely; the parser then reports it.
    """
    import re

    global _TOML_TOKENS
    if _TOML_TOKENS is None:
        _TOML_TOKENS = re.compile(r"[\[\]{}#\"']")
    depth = deepest = 0
    i, n = 0, len(text)
    while True:
        m = _TOML_TOKENS.search(text, i)
        if m is None:
            return deepest
        c, i = m.group(), m.start()
        if c == "#":
            end = text.find("\n", i)
            i = n if end < 0 else end + 1
        elif c in "\"'":
            i = _string_end(text, i, c)
        elif c in "[{":
            depth += 1
            deepest = max(deepest, depth)
            if deepest > limit:
                return deepest
            i += 1
        else:
            depth = max(depth - 1, 0)
            i += 1


def _string_end(text: str, i: int, quote: str) -> int:
    """Index after the TOML string starting at ``text[i]`` (basic strings have backslash escapes)."""
    n = len(text)
    triple = text.startswith(quote * 3, i)
    j = i + (3 if triple else 1)
    while j < n:
        c = text[j]
        if c == "\\" and quote == '"':
            j += 2
            continue
        if c == quote:
            if not triple:
                return j + 1
            if text.startswith(quote * 3, j):
                j += 3
                while j < n and text[j] == quote:  # up to two quotes may end the content
                    j += 1
                return j
        elif c == "\n" and not triple:
            return j + 1  # an unterminated string: the parser reports it
        j += 1
    return n


def read_toml(path, *, limit: int = MAX_INPUT_BYTES, depth: int = MAX_TOML_DEPTH) -> dict:
    """Parse a TOML input file within the size and nesting limits.

    Raises:
        InputFileError: not a regular file, too large, not UTF-8, or nested deeper than ``depth``.
        tomllib.TOMLDecodeError: invalid TOML.
        OSError: the operating system refused the read.
    """
    import tomllib

    data = read_input_bytes(path, limit=limit)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(f"not UTF-8 text: {exc}") from None
    found = toml_depth(text, limit=depth)
    if found > depth:
        raise InputFileError(f"arrays or tables nested more than {depth} deep; at most {depth} levels are read")
    return tomllib.loads(text)


_PRECISION = contextvars.ContextVar("eomopt_float_precision", default=FULL_PRECISION)

#: errno values that are faults of the machine during a write, not of the path (exit code 1).
_WRITE_FAULTS = {errno.EFBIG, errno.ENOSPC, errno.EIO, errno.EDQUOT}


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _kind(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a regular file"


def _reason(exc: OSError) -> str:
    """The operating system's reason for an error, in words (with a hint for the common ones)."""
    text = exc.strerror or str(exc)
    hints = {errno.EFBIG: " (the file-size limit, ulimit -f, was reached)", errno.ENOSPC: " (the disk is full)",
             errno.EROFS: "", errno.EDQUOT: " (disk quota exceeded)"}
    return text + hints.get(exc.errno, "")


def _target(path, what: str) -> Path:
    """The file a write to ``path`` lands in (a symbolic link's target); refuse a non-regular file."""
    if isinstance(path, str) and not path.strip():
        raise OutputError("no file name given", path=path, what=what)
    path = Path(path)
    try:
        if path.is_symlink():
            path = Path(os.path.realpath(path))
        st = os.stat(path)
    except FileNotFoundError:
        return path
    except NotADirectoryError:
        _existing_ancestor(path, what)  # names the parent that is a file
        raise OutputError("a parent of it is not a directory", path=path, what=what) from None
    except OSError as exc:
        raise OutputError(f"cannot use it: {_reason(exc)}", path=path, what=what) from None
    if not stat.S_ISREG(st.st_mode):
        raise OutputError(f"it is {_kind(st.st_mode)}; eomopt writes regular files only "
                          "(give a file name, e.g. out/result.csv)", path=path, what=what)
    return path


def _existing_ancestor(path: Path, what: str) -> Path:
    """The nearest ancestor of ``path`` that exists; it must be a directory."""
    parent = path.parent if str(path.parent) else Path(".")
    while not os.path.lexists(parent):
        if parent == parent.parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{parent} is not a directory", path=path, what=what)
    return parent


def _probe(directory: Path, path: Path, what: str) -> None:
    """Create and delete a file in ``directory``: the honest test that a write there can succeed."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".eomopt-probe.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise OutputError(f"cannot create files in {directory}: {_reason(exc)}", path=path, what=what) from None
    os.close(fd)
    os.unlink(tmp)


def check_output_file(path, *, what: str = "output") -> Path:
    """Check, before any work, that ``path`` can be written as a regular file.

    Args:
        path: the file to be written (it may exist; its folders may not exist yet).
        what: how the path was given, for the message (e.g. ``--output``).

    Returns:
        The path that will be written (a symbolic link resolved).

    Raises:
        OutputError: the path exists and is not a regular file, a parent is not a folder,
            or no file can be created in the folder (read-only, permissions, ...).
    """
    target = _target(path, what)
    _probe(_existing_ancestor(target, what), target, what)
    return target


def check_output_dir(path, *, what: str = "output directory") -> Path:
    """Check, before any work, that ``path`` is (or can become) a folder files can be written into.

    Raises:
        OutputError: ``path`` exists and is not a folder, or files cannot be created in it
            (or in its nearest existing ancestor, when it does not exist yet).
    """
    if isinstance(path, str) and not path.strip():
        raise OutputError("no directory given", path=path, what=what)
    path = Path(path)
    if os.path.lexists(path) and not path.is_dir():
        try:
            kind = _kind(os.stat(path).st_mode) if not path.is_file() else "a file"
        except OSError:
            kind = "a broken link"
        raise OutputError(f"it is {kind}, not a directory", path=path, what=what)
    directory = path if path.is_dir() else _existing_ancestor(path / "x", what)
    _probe(directory, path, what)
    return path


def write_bytes_atomic(path, data: bytes, *, what: str = "output") -> Path:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, then a rename.

    Readers never see a half-written file, and a failure leaves the old file (or none).
    An existing file keeps its permissions; a new one gets ``0666 & ~umask``.

    Raises:
        OutputError: ``path`` exists and is not a regular file, or the operating system
            refused a step (the message names the file and the reason).
    """
    return write_parts_atomic(path, (data,), what=what)


def write_parts_atomic(path, parts, *, what: str = "output") -> Path:
    """:func:`write_bytes_atomic` of the concatenation of ``parts`` (an iterable of bytes or str,
    str as UTF-8), written one part at a time: the whole file is never held in memory.

    An exception raised by the iterable leaves the old file (or none), like a failed write.
    """
    path = _target(path, what)
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        mode = 0o666 & ~_umask()
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as fh:
            for part in parts:
                fh.write(part.encode("utf-8") if isinstance(part, str) else part)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)  # mkstemp makes 0600
        _target(path, what)  # nothing turned the target into a device or folder meanwhile
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        # a fault of the machine while writing (exit 1), or a path that cannot be written (exit 2)
        code = 1 if exc.errno in _WRITE_FAULTS else 2
        raise OutputError(f"could not write it: {_reason(exc)}; any previous file is unchanged",
                          path=path, what=what, exit_code=code) from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return path


def write_text_atomic(path, text: str, *, what: str = "output") -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically; see :func:`write_bytes_atomic`."""
    return write_bytes_atomic(path, text.encode("utf-8"), what=what)


def _check_precision(precision) -> int:
    if isinstance(precision, bool) or not isinstance(precision, int) or not 1 <= precision <= 17:
        raise ValueError(f"precision must be an integer from 1 to 17 significant digits, got {precision!r}")
    return precision


@contextlib.contextmanager
def float_precision(digits: int):
    """Within the block, :func:`write_csv` writes floats with ``digits`` significant digits by default.

    ``eomopt reproduce`` writes ``reports/`` inside ``with float_precision(REPORT_PRECISION)``.
    """
    token = _PRECISION.set(_check_precision(digits))
    try:
        yield
    finally:
        _PRECISION.reset(token)


def write_csv(frame, path, *, columns=None, precision: int | None = None) -> Path:
    """Write ``frame`` to ``path`` atomically (see :func:`write_bytes_atomic`).

    Args:
        frame: the table.
        path: the CSV file.
        columns: columns to write, in order (default all).
        precision: significant digits of floats (``%.{precision}g``). Default: 17, which
            round-trips every double so that equal inputs give byte-identical files, or
            the digits of an enclosing :func:`float_precision` block.
    """
    precision = _check_precision(_PRECISION.get() if precision is None else precision)
    if columns is not None:
        frame = frame[list(columns)]
    text = frame.to_csv(index=False, float_format=f"%.{precision}g", lineterminator="\n")
    return write_text_atomic(path, text)


def save_figure(fig, path, **kwargs) -> Path:
    """Save a matplotlib figure atomically (format from the suffix); ``kwargs`` go to ``savefig``.

    A PNG with at most ``dpi`` given is drawn once (:func:`_png_drawn_once`): ``savefig`` draws a
    figure with a layout engine twice, once to lay it out and once to render it; the bytes are
    the same.
    """
    path = Path(path)
    fmt = kwargs.pop("format", None) or (path.suffix.lstrip(".") or "png")
    if fmt == "png" and set(kwargs) <= {"dpi"}:
        data = _png_drawn_once(fig, kwargs.get("dpi"))
        if data is not None:
            return write_bytes_atomic(path, data)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, **kwargs)
    return write_bytes_atomic(path, buf.getvalue())


def _png_drawn_once(fig, dpi) -> bytes | None:
    """The PNG ``fig.savefig(format="png", dpi=dpi)`` writes, from one Agg draw (layout and rendering in the
    same pass), as matplotlib's own ``print_png`` encodes it; None when the savefig settings are not the
    defaults this reproduces (then savefig runs)."""
    import matplotlib as mpl
    from matplotlib import image
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    rc = mpl.rcParams
    if rc["savefig.facecolor"] != "auto" or rc["savefig.edgecolor"] != "auto" or rc["savefig.transparent"] \
            or rc["savefig.bbox"] is not None or rc["savefig.pad_inches"] != 0.1:
        return None
    dpi = fig.dpi if dpi is None or dpi == "figure" else float(dpi)
    old_canvas, old_dpi = fig.canvas, fig.dpi
    try:
        fig.set_dpi(dpi)
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        buf = io.BytesIO()
        image.imsave(buf, canvas.buffer_rgba(), format="png", origin="upper", dpi=fig.dpi,
                     metadata={"Software": f"Matplotlib version{mpl.__version__}, https://matplotlib.org/"})
        return buf.getvalue()
    finally:
        fig.set_dpi(old_dpi)
        fig.set_canvas(old_canvas)
