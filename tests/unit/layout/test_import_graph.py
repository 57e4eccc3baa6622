"""The architecture's import rule, checked over the tree's source (parsed with ast, not executed).

- A service (``services/<name>/``, the stack included) imports ``shared`` and its own package, nothing else of
  the project: no other service, no evaluation, training, benchmark or test code.
- ``shared`` imports nothing of the project but itself; ``broker/`` (the broker's tooling) only ``shared``.
- ``services/cli.py`` (the ``inus`` command) imports services and tools only inside the function that runs
  them, so ``inus run backend`` loads the back end and no more.
- Runtime dependencies (``[project.dependencies]``) are what ``services/``, ``shared/`` and ``broker/`` import,
  and they import nothing that is not one.
"""

from __future__ import annotations

import ast
import importlib.metadata
import re
import subprocess
import sys
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
PROJECT = ("services", "shared", "evaluation", "training", "bench", "tests", "broker", "deploy")


@dataclass(frozen=True)
class Import:
    """One imported module name, where it is, and whether it runs when the module is imported."""

    path: Path
    line: int
    module: str
    top_level: bool


def module_name(path: Path) -> list[str]:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def imports(path: Path) -> Iterator[Import]:
    """Every import of ``path`` as an absolute module name (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module_name(path) if path.name == "__init__.py" else module_name(path)[:-1]
    top = {id(node) for node in tree.body}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield Import(path, node.lineno, alias.name, id(node) in top)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                name = ".".join([*base, node.module] if node.module else base)
            else:
                name = node.module or ""
            for alias in node.names:
                # "from services.x import y" may import the module services.x.y
                yield Import(path, node.lineno, f"{name}.{alias.name}" if alias.name != "*" else name, id(node) in top)


def sources(*folders: str) -> list[Path]:
    return sorted(p for folder in folders for p in (ROOT / folder).rglob("*.py"))


def is_project(module: str) -> bool:
    return module.split(".", maxsplit=1)[0] in PROJECT


def service_of(path: Path) -> str | None:
    parts = path.relative_to(ROOT).parts
    return parts[1] if parts[0] == "services" and len(parts) > 2 else None


def where(i: Import) -> str:
    return f"{i.path.relative_to(ROOT)}:{i.line} imports {i.module}"


def test_services_import_only_shared_and_themselves() -> None:
    wrong = []
    for path in sources("services"):
        service = service_of(path)
        if service is None:
            continue  # services/cli.py and services/__init__.py: below
        for i in imports(path):
            if not is_project(i.module):
                continue
            parts = i.module.split(".")
            if parts[0] == "shared" or parts[:2] == ["services", service]:
                continue
            wrong.append(where(i))
    assert wrong == []


def test_shared_imports_nothing_of_the_project_but_itself() -> None:
    wrong = [
        where(i)
        for p in sources("shared")
        for i in imports(p)
        if is_project(i.module) and i.module.split(".")[0] != "shared"
    ]
    assert wrong == []


def test_broker_tooling_imports_only_shared_and_itself() -> None:
    allowed = ("shared", "broker")
    wrong = [
        where(i)
        for p in sources("broker")
        for i in imports(p)
        if is_project(i.module) and i.module.split(".", maxsplit=1)[0] not in allowed
    ]
    assert wrong == []


def test_the_inus_command_imports_services_and_tools_only_when_it_runs_them() -> None:
    cli = ROOT / "services" / "cli.py"
    eager = [where(i) for i in imports(cli) if i.top_level and is_project(i.module)]
    assert eager == []


def test_the_rule_sees_a_forbidden_import(tmp_path: Path) -> None:
    """The checker itself: a relative import that climbs into another service is caught."""
    fake = ROOT / "services" / "detection" / "zz_import_graph_probe.py"
    fake.write_text("from ..tracking import mot\nfrom . import config\n", encoding="utf-8")
    try:
        found = [i.module for i in imports(fake)]
    finally:
        fake.unlink()
    assert found == ["services.tracking.mot", "services.detection.config"]


def _loaded_after(statement: str) -> set[str]:
    code = f"import sys\n{statement}\nprint('\\n'.join(sorted(sys.modules)))"
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120, check=True
    )
    return set(done.stdout.split())


def test_inus_run_backend_loads_the_back_end_and_no_other_service() -> None:
    loaded = _loaded_after("from services import cli; cli.build_parser(); import services.backend.service")
    assert "open3d" not in loaded
    others = {m.split(".")[1] for m in loaded if m.startswith("services.") and m.count(".") >= 1}
    assert others <= {"backend", "cli"}, others
    assert not {m for m in loaded if m.split(".")[0] in ("evaluation", "training")}


# --- runtime dependencies ---------------------------------------------------------------------------------------

NOT_IMPORTED = {
    "nx-27017": "a MongoDB-protocol server the stack starts as a process (services/stack/servers.py)",
}
"""Runtime dependencies that no module imports, and why they are still needed at run time."""


def normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def requirement_name(spec: str) -> str:
    match = re.match(r"[A-Za-z0-9][A-Za-z0-9._-]*", spec)
    assert match, spec
    return normalise(match.group(0))


def third_party(folders: tuple[str, ...]) -> dict[str, list[str]]:
    """Distribution name -> the places importing it, over ``folders``."""
    dists = importlib.metadata.packages_distributions()
    found: dict[str, list[str]] = {}
    for path in sources(*folders):
        for i in imports(path):
            top = i.module.split(".", maxsplit=1)[0]
            if not top or top in sys.stdlib_module_names or is_project(i.module):
                continue
            # a module of an extra that is not installed here goes by its own name
            name = dists.get(top, [top])[0]
            found.setdefault(normalise(name), []).append(where(i))
    return found


def test_runtime_dependencies_are_what_the_services_import() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    runtime = {requirement_name(r) for r in project["dependencies"]}
    optional = {requirement_name(r) for extra in project["optional-dependencies"].values() for r in extra}
    used = third_party(("services", "shared", "broker"))
    missing = {d: places[:2] for d, places in used.items() if d not in runtime and d not in optional}
    assert missing == {}, "imported at run time but not a dependency"
    assert {d for d in used if d not in runtime} == set(), "a service needs an optional extra"
    unused = runtime - set(used) - {normalise(n) for n in NOT_IMPORTED}
    assert unused == set(), "runtime dependencies that no service imports (move them to an extra)"
