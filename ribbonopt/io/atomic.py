"""Atomic writes: a file is complete or absent, never half-written."""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path

__all__ = ["OutputError", "write_bytes", "write_text", "write_json", "save_figure", "close_figure", "json_safe", "jsonable",
           "FIGURE_FORMATS", "figure_format", "figure_file", "render_figure"]

#: The formats a stage draws its figures in (``--figure-format``): PNG (the default, what
#: the reports embed), SVG (vector, embedded in the reports as an image) and PDF (vector,
#: for print and LaTeX; the reports link it, browsers embed a PDF poorly).
FIGURE_FORMATS = ("png", "svg", "pdf")


class OutputError(OSError):
    """An output file cannot be written where it was asked for (a folder in the way, no
    permission, no such place); the message names the path and the reason."""


def write_bytes(path: str | Path, data: bytes) -> Path:
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{path}: is a folder; give a file name")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"{path}: cannot write here ({exc.strerror or exc})") from None
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; results are ordinary files
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(f"{path}: cannot write ({exc.strerror or exc})") from None
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path: str | Path, text: str) -> Path:
    return write_bytes(path, text.encode("utf-8"))


def jsonable(o):
    import numpy as np

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def json_safe(obj):
    """A copy with non-finite floats as None (JSON has no inf/NaN; None reads "not available")."""
    import math

    import numpy as np

    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def write_json(path: str | Path, obj) -> Path:
    return write_text(path, json.dumps(obj, indent=2, default=jsonable, allow_nan=False) + "\n")


def close_figure(fig) -> None:
    """Release a figure pyplot made; a bare :class:`matplotlib.figure.Figure` (what
    ribbonopt's figure code makes) holds nothing that needs closing."""
    if getattr(getattr(fig, "canvas", None), "manager", None) is not None:
        import matplotlib.pyplot as plt

        plt.close(fig)


def figure_format(figures) -> str | None:
    """A stage's ``figures`` argument as a format: None for no figures (False, None),
    png for True, else one of :data:`FIGURE_FORMATS`."""
    if figures is True:
        return "png"
    if not figures:
        return None
    if figures not in FIGURE_FORMATS:
        raise ValueError(f"figure format {figures!r}; allowed: {', '.join(FIGURE_FORMATS)}")
    return str(figures)


def figure_file(path: str | Path, fmt: str | None) -> Path:
    """``path`` (a figure's name, e.g. ``mode_shapes.png``) in format ``fmt`` (None: as named)."""
    path = Path(path)
    return path if fmt is None else path.with_suffix("." + fmt)


#: no creation date in a vector figure, so that drawing it again writes the same bytes
_NO_DATE = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}


def render_figure(fig, fmt: str, dpi: int = 120) -> bytes:
    """``fig`` as the bytes of a ``fmt`` file; drawing the same figure again gives the same
    bytes (no date; SVG element ids from a fixed salt, not random)."""
    from matplotlib import rc_context

    buf = io.BytesIO()
    with rc_context({"svg.hashsalt": "ribbonopt"}):
        fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight", **({"metadata": _NO_DATE[fmt]} if fmt in _NO_DATE else {}))
    close_figure(fig)  # a pyplot figure is written once; keeping it open only holds memory
    return buf.getvalue()


def save_figure(path: str | Path, fig, dpi: int = 120, fmt: str | None = None) -> Path:
    """Write ``fig`` to ``path``, in ``fmt`` when given (the suffix replaced), else in its suffix's format."""
    path = figure_file(path, fmt)
    return write_bytes(path, render_figure(fig, path.suffix.lstrip(".") or "png", dpi))
