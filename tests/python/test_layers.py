"""The direction of imports inside python/egohumanoid (read with ast, nothing imported): the layer
order of the Layout in the project's architecture notes (docs/architecture.md), bottom-up, each package importing only from
its own layer or below. Packages named on one line of the Layout are ordered left to right
(formats/ below align/, policy/ below sim/, ...). Function-level imports count too, and so do
``importlib.import_module("egohumanoid...")`` / ``import_module("...")`` calls with a literal name.

Two places where the code taught us better than the Layout (README "Architecture" says so): learn/
(the VLA model, its data and training; it needs only formats/) sits below policy/, whose ``vla:`` kind
wraps it, and the policy side of openpi's protocol (the ``openpi:`` kind, the wire format) lives in
policy/openpi/, below the server (serve/) that deploys policies. executors.py (local / Ray batch
work) is a foundation module."""

from __future__ import annotations

import ast
from pathlib import Path

PKG_ROOT = Path(__file__).resolve().parents[2] / "python" / "egohumanoid"

#: Bottom-up. The first entry holds the top-level foundation modules (paths.py, config.py, spec.py).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("paths", "config", "spec", "policy_input", "executors", "__init__"),
    ("geometry",),
    ("transport",),
    ("model",),
    ("native",),
    ("formats",),
    ("align",),
    ("learn",),
    ("policy",),
    ("sim",),
    ("robot",),
    ("tasks",),
    ("deploy",),
    ("eval",),
    ("demos",),
    ("dataset",),
    ("capture",),
    ("serve",),
    ("experiment",),
    ("bench",),
    ("cli",),
)
LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}

#: Known violations, each with the reason it is still there. Empty this as they are fixed.
EXCEPTIONS: dict[tuple[str, str], str] = {
    ("policy/scripted.py", "sim"): "scripted:grasp reaches by the table scene's box offset (sim.scenes); "
    "that fact belongs to the task scenes (issue 9)",
}


def _package(rel: Path) -> str:
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def imports(path: Path) -> list[str]:
    """Every egohumanoid module ``path`` imports (absolute names; relative imports resolved)."""
    return imports_in(path.read_text(), path.relative_to(PKG_ROOT))


def _import_module_literal(node: ast.Call) -> str | None:
    """The module named by ``importlib.import_module("NAME")`` or ``import_module("NAME")`` (a string
    literal, absolute), else None."""
    f = node.func
    named = (
        isinstance(f, ast.Attribute)
        and f.attr == "import_module"
        and isinstance(f.value, ast.Name)
        and f.value.id == "importlib"
    ) or (isinstance(f, ast.Name) and f.id == "import_module")
    if named and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
        return node.args[0].value
    return None


def imports_in(source: str, rel: Path) -> list[str]:
    """The egohumanoid modules imported by ``source``, a module at ``rel`` under python/egohumanoid."""
    here = ["egohumanoid", *rel.parts[:-1]]
    out = []
    for node in ast.walk(ast.parse(source, str(rel))):
        if isinstance(node, ast.Call) and (name := _import_module_literal(node)) is not None:
            out.append(name)
        elif isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(here[: len(here) - node.level + 1] + ([node.module] if node.module else []))
            if base == "egohumanoid":  # from egohumanoid import spec, config
                out += [f"egohumanoid.{a.name}" for a in node.names]
            else:
                out.append(base)
    return [m for m in out if m == "egohumanoid" or m.startswith("egohumanoid.")]


def _modules():
    return sorted(p for p in PKG_ROOT.rglob("*.py") if "__pycache__" not in p.parts)


def _target(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_package_has_a_layer():
    missing = sorted({_package(p.relative_to(PKG_ROOT)) for p in _modules()} - set(LAYER))
    assert not missing, (
        f"packages {missing} are not in the Layout: add them to docs/architecture.md "
        f"(import layering) and to LAYERS here, at the layer they belong to"
    )


def test_imports_go_down_the_layers():
    bad = []
    for p in _modules():
        rel = p.relative_to(PKG_ROOT)
        src = _package(rel)
        for m in imports(p):
            dst = _target(m)
            if dst == src or dst not in LAYER or LAYER[dst] <= LAYER[src]:
                continue
            if (str(rel), dst) not in EXCEPTIONS:
                bad.append(f"{rel} ({src}) imports {m} ({dst}, a higher layer)")
    assert not bad, "imports against the layer order of ARCHITECTURE.md:\n" + "\n".join(bad)


def test_exceptions_are_still_needed():
    """An exception that no longer happens must be removed (so the list only shrinks)."""
    seen = {(str(p.relative_to(PKG_ROOT)), _target(m)) for p in _modules() for m in imports(p)}
    stale = [k for k in EXCEPTIONS if k not in seen]
    assert not stale, f"EXCEPTIONS no longer needed, remove them: {stale}"


def test_sim_never_imports_deploy():
    bad = [
        (str(p.relative_to(PKG_ROOT)), m)
        for p in _modules()
        if p.relative_to(PKG_ROOT).parts[0] == "sim"
        for m in imports(p)
        if m.startswith("egohumanoid.deploy")
    ]
    assert not bad, f"the fake robot must not depend on the robot-side stack: {bad}"


def test_policy_client_never_imports_sim():
    client = PKG_ROOT / "deploy" / "policy_client.py"
    bad = [m for m in imports(client) if m.startswith("egohumanoid.sim")]
    assert not bad, f"the policy client runs on the robot, without MuJoCo: it imports {bad}"


def test_the_old_lcm_modules_are_gone():
    """One transport layer: the four places LCM code used to live in are deleted (no shims)."""
    for rel in ("lcm_util.py", "deploy/channels.py", "deploy/lcmlog.py", "deploy/recorder.py"):
        assert not (PKG_ROOT / rel).exists(), rel
    users = [
        (str(p.relative_to(PKG_ROOT)), m)
        for p in _modules()
        for m in imports(p)
        if m in ("egohumanoid.lcm_util", "egohumanoid.deploy.channels", "egohumanoid.deploy.lcmlog")
    ]
    assert not users


def test_the_checker_sees_imports():
    """The ast walk finds absolute, relative, ``from egohumanoid import x`` and function-level imports."""
    src = "\n".join(
        [
            "import egohumanoid.deploy.launcher",
            "from egohumanoid import spec",
            "from ..transport import channels",
            "def f():",
            "    from .scenes import get_scene",
        ]
    )
    assert imports_in(src, Path("sim/probe.py")) == [
        "egohumanoid.deploy.launcher",
        "egohumanoid.spec",
        "egohumanoid.transport",
        "egohumanoid.sim.scenes",
    ]


def test_the_checker_sees_import_module_calls():
    """``importlib.import_module("literal")`` and ``import_module("literal")`` count as imports; a name
    that is not a literal, another function's call or another object's import_module do not."""
    src = "\n".join(
        [
            "import importlib",
            "from importlib import import_module",
            "def f():",
            "    return importlib.import_module('egohumanoid.bench.controller')",
            'g = import_module("egohumanoid.eval.cli")',
            "name = 'egohumanoid.serve'",
            "h = importlib.import_module(name)",
            "i = loader.import_module('egohumanoid.demos')",
            "j = load_module('egohumanoid.cli')",
            "k = importlib.import_module('numpy')",
        ]
    )
    assert sorted(imports_in(src, Path("deploy/probe.py"))) == ["egohumanoid.bench.controller", "egohumanoid.eval.cli"]
