"""The dependency rules of docs/architecture.md, checked on the imports the code really has.

Every module of the five folders is parsed (imports inside functions count too) and its
module name is derived from pyproject.toml's folder mapping, so a new module is covered
without anyone listing it.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _package_dirs() -> dict[str, Path]:
    config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    mapping = config["tool"]["setuptools"]["package-dir"]
    return {name: REPO / folder for name, folder in mapping.items()}


def _module_name(path: Path, dirs: dict[str, Path]) -> str:
    # the deepest mapped folder holding the file names its package (proto/common is pdqik.common)
    name, folder = max(
        ((n, d) for n, d in dirs.items() if path.is_relative_to(d)), key=lambda item: len(item[1].parts)
    )
    rest = path.relative_to(folder).with_suffix("").parts
    if rest and rest[-1] == "__init__":
        rest = rest[:-1]
    return ".".join((name, *rest))


@dataclass(frozen=True)
class Module:
    name: str
    path: Path
    imports: frozenset[str]


def _imports(path: Path, name: str) -> frozenset[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)  # "from pkg import module"
    return frozenset(found)


def _modules() -> list[Module]:
    dirs = _package_dirs()
    files = sorted({p for d in dirs.values() for p in d.rglob("*.py") if "pdqik_pb2" not in p.name})
    out = []
    for path in files:
        name = _module_name(path, dirs)
        out.append(Module(name, path, _imports(path, name)))
    return out


MODULES = _modules()


def _in(name: str, *packages: str) -> bool:
    return any(name == p or name.startswith(p + ".") for p in packages)


def _violations(
    scope: tuple[str, ...], forbidden: tuple[str, ...], allowed_inside: tuple[str, ...] = ()
) -> list[str]:
    bad = []
    for m in MODULES:
        if not _in(m.name, *scope) or _in(m.name, *allowed_inside):
            continue
        bad.extend(f"{m.name} imports {i}" for i in sorted(m.imports) if _in(i, *forbidden))
    return bad


def test_every_folder_of_the_mapping_holds_modules():
    names = {m.name.split(".")[1] for m in MODULES}
    assert names == {"proto", "common", "client", "server", "bench"}
    assert len(MODULES) > 60


def test_the_solver_core_imports_no_zenoh_no_rerun_and_nothing_of_the_process_or_the_clients():
    assert (
        _violations(
            ("pdqik.server.core",),
            (
                "zenoh",
                "rerun",
                "pdqik.server.runtime",
                "pdqik.server.viewer",
                "pdqik.client",
                "pdqik.bench",
                "pdqik.proto.transport",
                "pdqik.proto.codec",
            ),
        )
        == []
    )


def test_the_contract_imports_nothing_of_the_server_the_clients_or_the_benchmarks():
    assert (
        _violations(
            ("pdqik.proto",), ("pdqik.server", "pdqik.client", "pdqik.bench", "casadi", "rerun", "matplotlib")
        )
        == []
    )


def test_the_common_helpers_need_only_numpy_tqdm_and_themselves():
    assert (
        _violations(
            ("pdqik.common",),
            (
                "pdqik.proto",
                "pdqik.server",
                "pdqik.client",
                "pdqik.bench",
                "zenoh",
                "casadi",
                "rerun",
                "matplotlib",
            ),
        )
        == []
    )


def test_the_clients_import_nothing_of_the_server_or_the_solver():
    assert (
        _violations(("pdqik.client",), ("pdqik.server", "pdqik.bench", "casadi", "rerun", "matplotlib")) == []
    )


def test_the_viewer_imports_nothing_of_the_loop():
    assert (
        _violations(
            ("pdqik.server.viewer",), ("pdqik.server.runtime", "pdqik.client", "pdqik.bench", "zenoh")
        )
        == []
    )


def test_nothing_imports_the_benchmarks():
    assert _violations(("pdqik",), ("pdqik.bench",), allowed_inside=("pdqik.bench",)) == []


def test_the_common_helpers_are_imported_under_one_name_only():
    # proto/common is also reachable as pdqik.proto.common in an editable install: never use that
    assert _violations(("pdqik",), ("pdqik.proto.common",)) == []


@pytest.mark.parametrize("heavy", ["casadi", "rerun", "matplotlib"])
def test_every_client_module_imports_in_a_fresh_interpreter_without_heavy_packages(heavy):
    names = [
        m.name
        for m in MODULES
        if _in(m.name, "pdqik.client", "pdqik.proto", "pdqik.common") and not m.name.endswith(".generate")
    ]
    code = (
        "import sys\n"
        + "".join(f"import {n}\n" for n in names)
        + f"print(sorted(m for m in sys.modules if m == {heavy!r} or m.startswith({heavy!r} + '.')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]", f"{heavy} was imported: {out.stdout}"
