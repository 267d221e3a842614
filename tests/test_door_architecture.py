"""No module but rwp/folder.py opens, writes, renames, lists or deletes a path itself.

A static scan (ast) of every module of rwp for the calls that touch a file by path: the
built-in ``open``, ``os`` and ``shutil`` file functions, ``tempfile``, pathlib's reading,
writing and deleting methods on a path, and the readers and writers of pandas, pyarrow,
numpy, matplotlib and Pillow given a path. Only the door may make them; the few modules
that touch files outside any results folder (the specs the user names, the package's own
sources, numba's and the per-law drivers' caches in the package) are listed with the
reason. The audit hook of tests/door_audit.py checks the same at run time for the flows
it runs; this scan also sees the C++ readers (Arrow) that raise no audit event.
"""

from __future__ import annotations

import ast
from pathlib import Path

RWP = Path(__file__).resolve().parents[1] / "rwp"
DOOR = "rwp.folder"

#: Functions that act on a file by path, whatever their argument.
FILE_FUNCTIONS = {
    "open", "io.open", "os.open", "os.fdopen", "os.remove", "os.unlink", "os.replace",
    "os.rename", "os.renames", "os.rmdir", "os.removedirs", "os.mkdir", "os.makedirs",
    "os.truncate", "os.symlink", "os.link", "os.chmod", "os.walk", "os.scandir",
    "os.listdir", "os.mkfifo",
}  # fmt: skip
FILE_MODULES = ("shutil.", "tempfile.")
#: pathlib methods that read, write, make or delete the file they are called on.
PATH_METHODS = {
    "read_text", "read_bytes", "write_text", "write_bytes", "unlink", "rmdir", "mkdir",
    "touch", "symlink_to", "hardlink_to", "open", "iterdir", "rglob", "rename", "chmod",
}  # fmt: skip
#: Library calls that open their first argument when it is a path.
PATH_READERS = {
    "read_csv", "read_json", "read_parquet", "read_table", "ParquetWriter", "write_table",
    "to_csv", "to_parquet", "to_json", "savefig", "load", "save", "savez",
    "savez_compressed", "loadtxt", "savetxt", "fromfile", "tofile",
}  # fmt: skip

#: Libraries whose readers and writers above open a path they are given.
LIBRARIES = {"pd", "pandas", "np", "numpy", "pq", "pa", "Image", "PILImage", "json"}
#: Methods of frames and figures that write to a path they are given.
FRAME_WRITERS = {"to_csv", "to_parquet", "to_json", "savefig", "tofile"}

#: (module, call) pairs that touch files outside any results folder, with the reason.
ALLOWED = {
    ("rwp.spec.safe_yaml", "open"): "reads the spec file the user names",
    ("rwp.runs.provenance", "os.open"): "digests a spec file of experiments/",
    ("rwp.runs.provenance", "os.fdopen"): "digests a spec file of experiments/",
    ("rwp.runs.provenance", "read_bytes"): "digests the package's own sources (code hash)",
    ("rwp.limits.timeopt", "read_bytes"): "digests the sources that build the NLP",
    ("rwp.sim.per_law", "read_text"): "the per-law compiled drivers' sources in the package",
    ("rwp.sim.per_law", "mkdir"): "the per-law compiled drivers' folder in the package",
    ("rwp.sim.per_law", "os.fdopen"): "the per-law compiled drivers' sources in the package",
    ("rwp.sim.per_law", "os.replace"): "the per-law compiled drivers' sources in the package",
    ("rwp.sim.per_law", "unlink"): "the per-law compiled drivers' sources in the package",
    ("rwp.sim.per_law", "tempfile.mkstemp"): "the per-law compiled drivers' sources",
    ("rwp.cli", "unlink"): "numba's cache files of rwp's functions in the package",
    ("rwp.claims.robustness", "tempfile.TemporaryDirectory"): (
        "names for the perturbed runs, held in memory, outside any results folder"
    ),
}


def _dotted(node: ast.AST) -> str:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return f"{base}.{node.attr}" if base else node.attr
    return ""


def _pathlike(node: ast.AST) -> bool:
    """An expression that is a path by its form: ``a / b``, ``Path(...)``, a string or an
    f-string, or a name or attribute that says it is one (``path``, ``*_path``)."""
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
        return True
    if isinstance(node, ast.Call) and _dotted(node.func).split(".")[-1] in ("Path", "PurePath"):
        return True
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return True
    if isinstance(node, ast.JoinedStr):
        return True
    if isinstance(node, ast.Attribute) and node.attr in ("parent", "with_name", "with_suffix"):
        return True
    name = _dotted(node).split(".")[-1].lower()
    return name == "path" or name.endswith("_path") or name in ("target", "stale", "entry")


def file_calls(source: str) -> list[tuple[int, str]]:
    """``(line, call)`` of every call in ``source`` that touches a file by path itself."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Call):
            continue
        name = _dotted(node.func)
        if name in FILE_FUNCTIONS or name.startswith(FILE_MODULES):
            found.append((node.lineno, name))
            continue
        if not isinstance(node.func, ast.Attribute):
            continue
        method = node.func.attr
        if method in PATH_METHODS and _pathlike(node.func.value):
            found.append((node.lineno, method))
        elif method in PATH_READERS and (
            _dotted(node.func.value).split(".")[0] in LIBRARIES or method in FRAME_WRITERS
        ):
            first = node.args[0] if node.args else None
            for kw in node.keywords:
                if kw.arg in ("path", "path_or_buf", "filepath_or_buffer", "fname", "where",
                              "source", "file"):  # fmt: skip
                    first = kw.value
            if first is not None and _pathlike(first):
                found.append((node.lineno, method))
    return found


def _modules() -> dict[str, Path]:
    return {
        ".".join(p.relative_to(RWP.parent).with_suffix("").parts).removesuffix(".__init__"): p
        for p in sorted(RWP.rglob("*.py"))
    }


def test_the_scan_sees_the_calls_it_looks_for():
    """The scan itself: each kind of call is found (so an empty result means something)."""
    snippet = "\n".join([
        "open(p)", "(root / 'x').read_bytes()", "Path(a).write_text('t')",
        "pd.read_csv(folder / 'm.csv')", "fig.savefig(out_path)", "shutil.rmtree(d)",
        "os.unlink(x)", "frame.to_csv(root / 'a.csv')", "stale.unlink()",
        "np.load(f'{root}/x.npz')", "pq.read_table(path)", "pd.read_csv('results/x.csv')",
    ])  # fmt: skip
    assert len(file_calls(snippet)) == 12
    clean = "\n".join([
        "here.read_bytes('x')", "Folder(root).write_bytes('a', b'')", "frame.to_csv(index=False)",
        "pd.read_csv(io.BytesIO(data))", "fig.savefig(buffer, format='png')", "s.replace('a', 'b')",
        "exp.read_csv('metrics.csv')",
    ])  # fmt: skip
    assert file_calls(clean) == []


def test_only_the_door_touches_files():
    offenders = []
    for name, path in _modules().items():
        if name == DOOR:
            continue
        for line, call in file_calls(path.read_text(encoding="utf-8")):
            if (name, call) not in ALLOWED:
                offenders.append(f"{path.relative_to(RWP.parent)}:{line}: {call}")
    assert offenders == [], "file access outside rwp/folder.py:\n" + "\n".join(offenders)


def test_every_allowed_call_is_still_there():
    """An allowance whose call went away is removed from the list (no stale exceptions)."""
    modules = _modules()
    present = {
        (name, call)
        for name, path in modules.items()
        for _, call in file_calls(path.read_text(encoding="utf-8"))
    }
    assert set(ALLOWED) <= present, set(ALLOWED) - present
