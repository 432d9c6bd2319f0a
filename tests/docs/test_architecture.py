"""docs/architecture.md names only what exists: every backticked name in it is found in the code.

A name is a module, a class, a function, a constant, an attribute (a method, a field, a slot, an
attribute its class assigns), a C identifier of the compiled sources, a file or folder of the
repo, a program, a flag, a robot file's table or an extra. A backticked call is checked as its
name, and a bare argument must be a parameter of it unless the call is quoted as the code has it.
Zenoh's and CasADi's own names count as theirs. Backticked code that is no name (a key pattern
with <...>, a command line, a formula) is left alone.
"""

from __future__ import annotations

import ast
import re
import tomllib
from collections import defaultdict
from functools import cache
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "architecture.md"
_SKIP_DIRS = {".venv", ".git", "out", "__pycache__", ".mypy_cache", ".ruff_cache", ".pytest_cache"}
_CALL = re.compile(r"^([A-Za-z_][\w.]*)\((.*)\)$")
_DOTTED = re.compile(r"^[A-Za-z_][\w]*(\.[A-Za-z_]\w*)*$")
_FILE_SUFFIXES = (".py", ".c", ".h", ".toml", ".json5", ".md", ".proto", ".csv", ".pyi")


def _repo_files() -> list[Path]:
    out = []
    for path in REPO.rglob("*"):
        rel = path.relative_to(REPO)
        if not (set(rel.parts) & _SKIP_DIRS):
            out.append(rel)
    return out


class Index:
    """What the code defines, read from its sources (nothing is imported)."""

    def __init__(self) -> None:
        self.paths = [p.as_posix() for p in _repo_files()]
        self.members: dict[str, set[str]] = defaultdict(set)  # a module's or a class's names
        self.params: dict[str, set[str]] = defaultdict(set)  # a function's parameters, by name
        self.names: set[str] = set()  # every defined name, anywhere
        self.source_text = ""
        for rel in self.paths:
            if rel.endswith(".py") and not rel.startswith(("tests/", "docs/")):
                self._python(rel)
        self.c_names = set()
        for rel in self.paths:
            if rel.endswith((".c", ".h")):
                text = (REPO / rel).read_text(encoding="utf-8")
                self.c_names |= set(re.findall(r"[A-Za-z_]\w*", text))
                self.source_text += text
        self._external()
        config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
        self.programs = set(config["project"]["scripts"])
        self.extras = set(config["project"]["optional-dependencies"])
        self.packages = {
            name: Path(folder).as_posix()
            for name, folder in config["tool"]["setuptools"]["package-dir"].items()
        }
        self.config_keys = set()  # the keys of pdqik's Zenoh configuration files
        for rel in self.paths:
            if rel.endswith(".json5"):
                self.config_keys |= set(re.findall(r"(\w+)\s*:", (REPO / rel).read_text(encoding="utf-8")))
        self.toml_text = (REPO / "pyproject.toml").read_text(encoding="utf-8") + "".join(
            (REPO / p).read_text(encoding="utf-8") for p in self.paths if p.startswith("robots/")
        )

    def _python(self, rel: str) -> None:
        text = (REPO / rel).read_text(encoding="utf-8")
        self.source_text += text
        tree = ast.parse(text)
        stem = Path(rel).stem
        module = self.members[stem]
        self.names.add(stem)
        for node in tree.body:
            for name in _defined(node):
                module.add(name)
                self.names.add(name)
            if isinstance(node, ast.ClassDef):
                self._class(node)
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                self.params[node.name] |= _params(node)

    def _class(self, node: ast.ClassDef) -> None:
        members = self.members[node.name]
        for item in node.body:
            members |= _defined(item)
            if isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef):
                self.params[f"{node.name}.{item.name}"] |= _params(item)
                if item.name == "__init__":
                    self.params[node.name] |= _params(item)
            if isinstance(item, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "__slots__" for t in item.targets
            ):
                members |= {e.value for e in ast.walk(item.value) if isinstance(e, ast.Constant)}
        for sub in ast.walk(node):  # what its methods assign: self.x = ...
            if (
                isinstance(sub, ast.Attribute)
                and isinstance(sub.ctx, ast.Store)
                and isinstance(sub.value, ast.Name)
                and sub.value.id == "self"
            ):
                members.add(sub.attr)
        self.names |= members

    def _external(self) -> None:
        """Zenoh's and CasADi's names (the code's own dependencies), by importing them."""
        import casadi
        import zenoh
        import zenoh.handlers

        for module in (zenoh, zenoh.handlers, casadi):
            for name in dir(module):
                obj = getattr(module, name)
                self.members[name] |= set(dir(obj)) if isinstance(obj, type) else set()
                self.names.add(name)
                if isinstance(obj, type):
                    self.names |= set(dir(obj))


def _defined(node: ast.stmt) -> set[str]:
    if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
        return {node.name}
    if isinstance(node, ast.Assign):
        return {t.id for t in node.targets if isinstance(t, ast.Name)} | {
            e.id for t in node.targets if isinstance(t, ast.Tuple) for e in t.elts if isinstance(e, ast.Name)
        }
    if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
        return {node.target.id}
    return set()


def _params(node: ast.FunctionDef | ast.AsyncFunctionDef) -> set[str]:
    a = node.args
    return {p.arg for p in (*a.posonlyargs, *a.args, *a.kwonlyargs)} - {"self", "cls"}


@cache
def index() -> Index:
    return Index()


def _names(token: str, idx: Index) -> bool:
    """A dotted name: each part a member of what the part before it names."""
    parts = token.split(".")
    if parts[0] == "pdqik":  # an import name: a mapped package's folder or module, then members
        return _import_name(parts, idx)
    if len(parts) == 1:
        return (
            token in idx.names
            or token in idx.c_names
            or token in idx.programs
            or token in idx.config_keys
            or _folder(token, idx)
        )
    owner = parts[0]
    for part in parts[1:]:
        if part not in idx.members.get(owner, set()):
            return False
        owner = part
    return True


def _import_name(parts: list[str], idx: Index) -> bool:
    for k in range(len(parts), 0, -1):  # the longest mapped package, then folders and a module
        folder = idx.packages.get(".".join(parts[:k]))
        if folder is None:
            continue
        rest = parts[k:]
        while rest and _folder(f"{folder}/{rest[0]}".lstrip("./"), idx):
            folder, rest = f"{folder}/{rest[0]}", rest[1:]
        if rest and _path(f"{folder}/{rest[0]}.py", idx):
            return _names(".".join([rest[0], *rest[1:]]), idx)
        return not rest
    return len(parts) == 1  # the namespace itself


def _folder(token: str, idx: Index) -> bool:
    return any(p == token or p.startswith(token + "/") for p in idx.paths)


def _path(token: str, idx: Index) -> bool:
    """A file or folder of the repo, or a file the code writes (its name quoted in the code)."""
    token = token.rstrip("/")
    return any(p == token or p.endswith("/" + token) for p in idx.paths) or f'"{token}"' in idx.source_text


def _call(name: str, args: str, token: str, idx: Index) -> bool:
    if token in idx.source_text:
        return True  # quoted as the code has it
    if not _names(name, idx):
        return False
    last = name.rsplit(".", 1)[-1]
    if f"{last}({args})" in idx.source_text:
        return True
    bare = [a.strip() for a in args.split(",") if re.fullmatch(r"\s*[A-Za-z_]\w*\s*", a)]
    params = idx.params.get(name, set()) | idx.params.get(last, set())
    literals = re.findall(r'"([^"]+)"', args)
    return all(b in params for b in bare) and all(_path(lit, idx) for lit in literals if "/" in lit)


#: What a backticked token is, by the first rule it matches: a pattern or code (no name), a flag,
#: a robot file's table or an extra, a call, a path, a name.
_KINDS = (
    ("pattern", lambda t: "<" in t or t.startswith(("~", "...")) or not t.strip()),
    ("flag", lambda t: t.startswith("--")),
    ("table", lambda t: re.fullmatch(r"\[[\w.]+\]", t) is not None),
    ("call", lambda t: _CALL.match(t) is not None),
    ("code", lambda t: " " in t),  # a command line, a formula
    ("path", lambda t: "/" in t or t.endswith(_FILE_SUFFIXES)),
    ("name", lambda t: _DOTTED.match(t) is not None),
)


def _kind(token: str) -> str:
    return next((kind for kind, test in _KINDS if test(token)), "code")


_CHECKS = {
    "flag": lambda t, idx: f'"{t}"' in idx.source_text,
    "table": lambda t, idx: t[1:-1] in idx.extras or t in idx.toml_text,
    "call": lambda t, idx: _call(*_CALL.match(t).groups(), t, idx),  # type: ignore[union-attr]
    "path": _path,
    "name": _names,
}


def check(token: str, idx: Index) -> bool | None:
    """True when the name exists, False when it does not, None for backticked code of no name."""
    checker = _CHECKS.get(_kind(token))
    return None if checker is None else checker(token, idx)


def test_every_backticked_name_in_the_architecture_page_exists():
    idx = index()
    tokens = sorted(set(re.findall(r"`([^`\n]+)`", DOC.read_text(encoding="utf-8"))))
    checked = {t: check(t, idx) for t in tokens}
    missing = [t for t, ok in checked.items() if ok is False]
    assert not missing, f"docs/architecture.md names what does not exist: {missing}"
    assert sum(ok is True for ok in checked.values()) >= 100  # the page is mostly names


def test_a_name_that_does_not_exist_is_caught():
    idx = index()
    for wrong in (
        "CompiledWire.decode_target",  # the class is WireCodec
        "Responder._encode(solver, target, client)",
        "server/runtime/wire_codec.py",
        "held.py",
        "Tracker.answer(pose, dt_s)",  # its parameters are target, dt_s
        "pdq_no_such_function",
        "--no-such-flag",
    ):
        assert check(wrong, idx) is False, wrong
    for right in ("WireCodec.decoder", "IkSolver(robot)", "csrc/pdq_track.c", "pdq_track_answer", "[motion]"):
        assert check(right, idx) is True, right
