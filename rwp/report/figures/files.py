"""Figure files: the one figure-writing policy of rwp (deterministic PNG and SVG bytes,
atomic writes) and the compacted PNG the HTML page embeds."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import matplotlib as mpl
from matplotlib.figure import Figure

from rwp.folder import FILE_MODE, Folder  # noqa: F401 - FILE_MODE re-exported

PNG_METADATA: dict[str, Any] = {"Software": None}
SVG_METADATA: dict[str, Any] = {"Date": None}
#: No creation date or producer stamp: identical figures give identical PDF bytes.
PDF_METADATA: dict[str, Any] = {"CreationDate": None, "Producer": None, "Creator": None}
#: Suffixes of the figure files rwp writes (``rwp.spec.schema.FIGURE_FORMATS``).
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
DETERMINISTIC_RC = {"svg.hashsalt": "rwp", "svg.fonttype": "none"}


def figure_bytes(fig: Figure, fmt: str) -> bytes:
    """Render ``fig`` as ``png``, ``svg`` or ``pdf`` bytes, deterministically: the one
    figure-writing policy of rwp (per-experiment figures through the runner and the
    report's own figures).

    SVG ids use a fixed hash salt, text stays text and no date is written; PNG carries no
    software stamp; PDF no date or producer. Identical figures give identical bytes.
    """
    metadata = {"png": PNG_METADATA, "svg": SVG_METADATA, "pdf": PDF_METADATA}[fmt]
    buffer = io.BytesIO()
    with mpl.rc_context(cast(Any, DETERMINISTIC_RC)):
        fig.savefig(buffer, format=fmt, metadata=metadata)
    return buffer.getvalue()


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through the door (:meth:`rwp.folder.Folder.write_bytes`: a
    temporary file beside it and a rename; the last component never written through a link)."""
    path = Path(path)
    Folder(path.parent).write_bytes(path.name, data)


def figure_files(fig: Figure, formats: Sequence[str] = ("png",)) -> dict[str, bytes]:
    """``{format: bytes}`` of ``fig`` for each of ``formats`` (see :func:`figure_bytes`)."""
    return {fmt: figure_bytes(fig, fmt) for fmt in formats}


def save_figure(fig: Figure, directory: Path, stem: str) -> tuple[Path, Path]:
    """Write ``<directory>/<stem>.png`` and ``.svg`` atomically; returns both paths."""
    paths = []
    for fmt, data in figure_files(fig, ("png", "svg")).items():
        path = Path(directory) / f"{stem}.{fmt}"
        write_bytes_atomic(path, data)
        paths.append(path)
    return paths[0], paths[1]


def compact_png(data: bytes, max_width: int = 1400) -> bytes:
    """A smaller PNG of the same figure for embedding in the HTML page: at most
    ``max_width`` pixels wide and reduced to a 256-colour palette (Pillow, deterministic).

    Line plots on a white ground lose nothing visible; the page stays under its size limit.
    """
    from PIL import Image as PILImage

    with PILImage.open(io.BytesIO(data)) as opened:
        image = opened.convert("RGB")
        if image.width > max_width:
            height = round(image.height * max_width / image.width)
            image = image.resize((max_width, height), PILImage.Resampling.LANCZOS)
        palette = image.quantize(
            colors=256, method=PILImage.Quantize.FASTOCTREE, dither=PILImage.Dither.NONE
        )
        out = io.BytesIO()
        palette.save(out, format="PNG", compress_level=9)
    return out.getvalue()
