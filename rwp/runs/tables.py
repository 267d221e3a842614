"""Result tables: column orders, deterministic CSV/JSON/Parquet writing, and their readers.

CSV (``metrics.csv`` and the analyses' tables): floats in the shortest form that reads back
as the same float64 (Python's ``repr``: ``0.30000000000000004``, ``1e-300``), infinity as
``inf``, missing values (a parameter a law does not have) as an empty field, booleans as
``True``/``False``, ``\\n`` line ends, columns and rows in a fixed order, so a stored value
equals the computed one. JSON: two-space indent, no NaN or infinity, ``\\n`` at the end.

Trajectories (``trajectories.parquet``): one Parquet file (pyarrow, zstd), long format, one
row per run and sample (:data:`TRAJECTORY_COLUMNS`, then the reference columns where the
reference ran), ``run_id``/``k`` as int64 and every signal as float64 (full precision), rows
ordered by ``run_id`` then ``k``, one row group per written block of runs.

Both are written block by block (:class:`MetricsWriter`, :class:`TrajectoryWriter`), so a
sweep's memory does not grow with its number of runs. Read them with :func:`read_metrics`
and :func:`read_trajectories` (the one way every part of the package reads them).
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Self

import numpy as np
import pandas as pd

from rwp import controllers
from rwp.folder import Folder, FolderError
from rwp.metrics import SUMMARY_COLUMNS
from rwp.runs.horizon import HORIZON_COLUMNS

#: ``float_format`` of ``DataFrame.to_csv``: None writes each float in its shortest
#: round-trip form (``repr``).
FLOAT_FORMAT: str | None = None

METRICS_FILE = "metrics.csv"
TRAJECTORIES_FILE = "trajectories.parquet"
#: The file of trajectories written before they were Parquet; still read.
LEGACY_TRAJECTORIES_FILE = "trajectories.csv"
#: Versions of the output formats; part of every experiment's cache key, so results written
#: in an older format are re-run rather than served.
OUTPUT_FORMATS = {"csv": "shortest-round-trip/2", "trajectories": "parquet-zstd-float64/1"}
#: Parquet compression of the trajectories.
PARQUET_COMPRESSION = "zstd"

#: Law parameters first in this order; parameters of other registered laws follow, sorted.
PARAM_ORDER = ("q21", "q22", "q11", "q12", "k1", "k2", "j1", "alpha", "r2", "q1", "q2", "r")
#: Law options first in this order; options of other registered laws follow, sorted.
OPTION_ORDER = ("f_variant", "scaling")

ID_COLUMNS = ("run_id", "experiment", "setup", "controller", "law")
#: Columns that say what one run started from and ran on: x(0), the bound |u| <= U, the plant.
RUN_SETUP_COLUMNS = ("x1_0_deg", "x2_0", "u_bound", "a", "b", "c", "Ts")
SETUP_COLUMNS = (
    "x1_0_rad",
    *RUN_SETUP_COLUMNS,
    "n_samples",
    "band_kind",
    "band_value",
    "holding_limit_deg",
)
#: Columns of ``rwp.metrics.summarise``, in its order.
METRIC_COLUMNS = SUMMARY_COLUMNS
#: Columns of ``rwp.sim.reference.compare``, present where the reference is on.
REFERENCE_COLUMNS = (
    "ref_settling_time_s",
    "ref_overshoot_pct",
    "ref_max_abs_dx1",
    "ref_max_abs_dx2",
    "ref_d_settling_time_s",
    "ref_d_overshoot_pct",
)
TRAJECTORY_COLUMNS = ("run_id", "k", "t", "x1", "x2", "u", "wheel_speed")
REFERENCE_TRAJECTORY_COLUMNS = ("x1_ref", "x2_ref", "u_ref", "wheel_speed_ref")


def _ordered(preferred: tuple[str, ...], present: set[str]) -> list[str]:
    return [p for p in preferred if p in present] + sorted(present - set(preferred))


def param_columns() -> list[str]:
    """Every parameter of every registered law, in :data:`PARAM_ORDER` first."""
    names = {p for law in controllers.names() for p in controllers.get(law).defaults}
    return _ordered(PARAM_ORDER, names)


def option_columns() -> list[str]:
    """Every option of every registered law, in :data:`OPTION_ORDER` first."""
    names = {o for law in controllers.names() for o in controllers.get(law).options}
    return _ordered(OPTION_ORDER, names)


def metrics_columns(with_reference: bool) -> list[str]:
    """The columns of a simulation's ``metrics.csv``, in order."""
    columns = [
        *ID_COLUMNS, *option_columns(), *param_columns(), *SETUP_COLUMNS, *METRIC_COLUMNS,
        *HORIZON_COLUMNS,
    ]  # fmt: skip
    return columns + list(REFERENCE_COLUMNS) if with_reference else columns


def csv_text(frame: pd.DataFrame, *, header: bool = True) -> str:
    """The frame as deterministic CSV text (see module docs); ``header=False`` for the
    rows of a block after the first."""
    buffer = io.StringIO()
    frame.to_csv(
        buffer,
        index=False,
        header=header,
        float_format=FLOAT_FORMAT,
        lineterminator="\n",
        na_rep="",
    )
    return buffer.getvalue()


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, pd.Timestamp):
        return value.isoformat()
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")


def _check_finite(value: Any, where: str) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{where}: {value!r} is not allowed in JSON (use a string or null)")
    if isinstance(value, dict):
        for key, item in value.items():
            _check_finite(item, f"{where}.{key}")
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            _check_finite(item, f"{where}[{i}]")


def json_text(data: Any) -> str:
    """Deterministic JSON text; NaN and infinity refused with the path of the offender."""
    plain = json.loads(json.dumps(data, default=_plain, allow_nan=True))
    _check_finite(plain, "$")
    return json.dumps(plain, indent=2, allow_nan=False, ensure_ascii=False) + "\n"


# ----------------------------------------------------------------------------- streaming writers


class _BlockWriter:
    """A file written block by block, staged by the door and renamed into place when closed
    (once, also on leaving a ``with`` block)."""

    path: Path
    _out: Any  # the open file or Parquet writer; None once closed

    _file: Any = None  # the door's staged file (renamed into place when closed)

    def close(self) -> None:
        if self._out is not None:
            self._out.close()
            self._out = None
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class MetricsWriter(_BlockWriter):
    """Write a CSV table block by block: the header, then each block's rows as they come.

    The text equals :func:`csv_text` of the blocks concatenated (every value is formatted on
    its own), so the file does not depend on how the rows were cut into blocks.
    """

    def __init__(self, path: Path | str, columns: Sequence[str]) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        self._file = Folder(self.path.parent).open_write(self.path.name)
        self._out = io.TextIOWrapper(self._file, encoding="utf-8", newline="")
        self._out.write(csv_text(pd.DataFrame(columns=self.columns)))
        self.rows = 0

    def write(self, frame: pd.DataFrame) -> None:
        """Append the rows of ``frame`` (its columns in :attr:`columns` order)."""
        assert self._out is not None, "writer closed"
        self._out.write(csv_text(frame[self.columns], header=False))
        self.rows += len(frame)


def trajectory_columns(with_reference: bool) -> list[str]:
    """The columns of ``trajectories.parquet``, in order."""
    return [*TRAJECTORY_COLUMNS, *(REFERENCE_TRAJECTORY_COLUMNS if with_reference else ())]


class TrajectoryWriter(_BlockWriter):
    """Write ``trajectories.parquet`` block by block (see module docs).

    Each :meth:`write` adds the samples of a block of runs as Parquet row groups; nothing of
    earlier blocks is kept in memory.
    """

    def __init__(self, path: Path | str, with_reference: bool) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        self._pa = pa
        self.path = Path(path)
        names = trajectory_columns(with_reference)
        self.signals = names[3:]
        self.schema = pa.schema(
            [("run_id", pa.int64()), ("k", pa.int64())] + [(n, pa.float64()) for n in names[2:]]
        )
        self._file = Folder(self.path.parent).open_write(self.path.name)
        self._out = pq.ParquetWriter(self._file, self.schema, compression=PARQUET_COMPRESSION)
        self.rows = 0

    def write(self, run_ids: np.ndarray, Ts: np.ndarray, signals: Mapping[str, np.ndarray]) -> None:
        """Append runs ``run_ids`` (sampled every ``Ts[i]`` s); ``signals[name]`` has shape
        ``(runs, n_samples)`` for every signal column."""
        assert self._out is not None, "writer closed"
        run_ids = np.asarray(run_ids, dtype=np.int64)
        n_runs = len(run_ids)
        n_samples = int(np.shape(signals[self.signals[0]])[1]) if n_runs else 0
        k = np.arange(n_samples, dtype=np.int64)
        Ts = np.asarray(Ts, dtype=float)
        arrays = [
            np.repeat(run_ids, n_samples),
            np.tile(k, n_runs),
            (k[None, :] * Ts[:, None]).ravel(),
            *(np.ascontiguousarray(signals[n], dtype=np.float64).ravel() for n in self.signals),
        ]
        table = self._pa.Table.from_arrays([self._pa.array(a) for a in arrays], schema=self.schema)
        self._out.write_table(table)
        self.rows += table.num_rows


# ----------------------------------------------------------------------------- readers


class ResultFileError(ValueError):
    """A result file is present but cannot be read (one-line message naming the file)."""


def _first_line(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def _read_bytes(path: Path, digests: Mapping[str, str] | None = None) -> bytes:
    """A result file's bytes through the door: a regular file, not reached by a link
    (:class:`ResultFileError`), or FileNotFoundError where absent. With ``digests`` (the
    experiment's manifest ``files``), only a listed file with its recorded SHA-256."""
    path = Path(path)
    digest = None
    if digests is not None:
        if path.name not in digests:
            raise ResultFileError(f"{path}: not among the digested outputs of its manifest")
        digest = str(digests[path.name])
    try:
        return Folder(path.parent).read_bytes(path.name, digest=digest)
    except FolderError as exc:
        if exc.missing:
            raise FileNotFoundError(f"{path}: file not found") from None
        raise ResultFileError(f"{exc}, not a result file rwp wrote") from None


def _read_csv(path: Path, digests: Mapping[str, str] | None = None) -> pd.DataFrame:
    """A result CSV (a regular file, not a link: :mod:`rwp.folder`; ``digests``: see
    :func:`_read_bytes`)."""
    data = _read_bytes(path, digests)
    try:
        return pd.read_csv(io.BytesIO(data), keep_default_na=True, na_values=[""])
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ResultFileError(f"{path}: unreadable CSV: {_first_line(exc)}") from None


def read_metrics(folder: Path | str, digests: Mapping[str, str] | None = None) -> pd.DataFrame:
    """``<folder>/metrics.csv`` as a frame: every float exactly as computed, ``inf`` as
    infinity, empty fields as NaN, ``True``/``False`` as booleans.

    Raises
    ------
    FileNotFoundError
        If the folder has no ``metrics.csv``.
    ResultFileError
        If it is unreadable.
    """
    return _read_csv(Path(folder) / METRICS_FILE, digests)


def trajectories_path(folder: Path | str) -> Path | None:
    """The trajectories file of an experiment folder (Parquet, or the older CSV), or None."""
    for name in (TRAJECTORIES_FILE, LEGACY_TRAJECTORIES_FILE):
        path = Path(folder) / name
        try:
            if Folder(path.parent).kind(name) is not None:
                return path
        except FolderError:
            return path  # read, and refused, by the reader
    return None


def read_trajectories(
    folder: Path | str,
    *,
    columns: Sequence[str] | None = None,
    run_ids: Sequence[int] | None = None,
    digests: Mapping[str, str] | None = None,
) -> pd.DataFrame:
    """The long-format trajectories of an experiment folder as a frame.

    Reads ``trajectories.parquet`` (or, in a folder written before that format, the
    ``trajectories.csv`` it has). ``columns`` selects columns (all by default); ``run_ids``
    keeps only those runs (read from the file's row groups, not all loaded first).

    Raises
    ------
    FileNotFoundError
        If the folder has no trajectories.
    ResultFileError
        If the file is unreadable or lacks a requested column.
    """
    path = trajectories_path(folder)
    if path is None:
        raise FileNotFoundError(f"{Path(folder) / TRAJECTORIES_FILE}: file not found")
    wanted = None if columns is None else list(columns)
    if path.suffix == ".csv":
        frame = _read_csv(path, digests)
        if run_ids is not None:
            frame = frame[frame["run_id"].isin(list(run_ids))].reset_index(drop=True)
        if wanted is not None:
            missing = [c for c in wanted if c not in frame.columns]
            if missing:
                raise ResultFileError(f"{path}: no column {missing[0]!r}")
            frame = frame[wanted]
        return frame
    import pyarrow as pa
    import pyarrow.parquet as pq

    filters = None if run_ids is None else [("run_id", "in", [int(i) for i in run_ids])]
    try:
        if digests is not None:  # verified whole, then parsed from memory
            handle = io.BytesIO(_read_bytes(path, digests))
        else:
            handle = Folder(path.parent).open_read(path.name)
    except FolderError as exc:
        if exc.missing:
            raise FileNotFoundError(f"{path}: file not found") from None
        raise ResultFileError(f"{exc}, not a result file rwp wrote") from None
    try:
        with handle:
            table = pq.read_table(handle, columns=wanted, filters=filters)
    except (pa.ArrowInvalid, pa.ArrowKeyError, OSError) as exc:
        raise ResultFileError(f"{path}: unreadable Parquet: {_first_line(exc)}") from None
    return table.to_pandas()
