"""The package's modules import one another in one direction: no circle among them, and
the physics imports nothing of the scenario (whose checks use the physics' models).

The imports are read from the source with `ast`, those inside functions included, so a
circle deferred into a function body counts too."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "stcpf_drake"


def modules(root: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of the package at `root`."""
    out = {}
    for path in root.rglob("*.py"):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _known(name: str, names) -> str | None:
    """`name` or its nearest enclosing module of the package; None outside it."""
    while name and name not in names:
        name = name.rpartition(".")[0]
    return name or None


def imports(name: str, path: Path, names) -> set[str]:
    """The package's modules that importing `name` runs: each one an import statement names,
    and the packages above it (their __init__ runs first), except the packages `name` lies in
    itself, which have run already."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    targets = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[:len(package.split(".")) - node.level + 1] \
                if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            # `from a import b` imports the module a.b if there is one, else a name of a.
            targets += [f"{module}.{alias.name}" if f"{module}.{alias.name}" in names
                        else module for alias in node.names]
    out = set()
    for target in targets:
        target = _known(target, names)
        while target is not None and target != name and not name.startswith(target + "."):
            out.add(target)
            target = _known(target.rpartition(".")[0], names)
    return out


def import_graph(root: Path) -> dict[str, set[str]]:
    names = modules(root)
    return {name: imports(name, path, names) for name, path in names.items()}


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_detector_finds_a_circle_deferred_into_a_function(tmp_path):
    root = tmp_path / "pkg"
    (root / "sub").mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "sub" / "__init__.py").write_text("from .leaf import f\n")
    (root / "sub" / "leaf.py").write_text("from ..top import CONSTANT\n\ndef f():\n    pass\n")
    (root / "top.py").write_text("CONSTANT = 1\n\ndef g():\n    from .sub.leaf import f\n")
    (root / "alone.py").write_text("import pkg.top\n")
    graph = import_graph(root)
    assert graph["pkg.top"] == {"pkg.sub", "pkg.sub.leaf"}
    assert graph["pkg.sub.leaf"] == {"pkg.top"}     # not its own package, pkg.sub
    assert graph["pkg.alone"] == {"pkg.top"}
    assert circles(graph) == [["pkg.sub", "pkg.sub.leaf", "pkg.top"]]
    (root / "top.py").write_text("CONSTANT = 1\n")
    assert circles(import_graph(root)) == []


def test_no_module_of_the_package_imports_itself_back():
    graph = import_graph(PACKAGE)
    assert {"stcpf_drake.scenario", "stcpf_drake.physics.plant", "stcpf_drake.cli"} <= set(graph)
    assert "stcpf_drake.physics.config" in graph["stcpf_drake.scenario"]
    assert "stcpf_drake.physics.plant" in graph["stcpf_drake.physics.config"]
    assert circles(graph) == []


def test_the_physics_imports_nothing_of_the_scenario():
    graph = import_graph(PACKAGE)
    physics = {name for name in graph
               if name == "stcpf_drake.physics" or name.startswith("stcpf_drake.physics.")}
    assert len(physics) > 5
    assert {name for name in physics if "stcpf_drake.scenario" in graph[name]} == set()


def test_a_tune_study_is_specified_run_and_reported_by_modules_of_their_own():
    """stcpf_drake.tune: the specification imports neither the runner nor the report, the
    report not the runner; each public name of the package is defined in the module of its
    job and imported from the package."""
    import stcpf_drake.tune as tune
    graph = import_graph(PACKAGE)
    spec, runner, report = (f"stcpf_drake.tune.{m}" for m in ("spec", "runner", "report"))
    assert not {runner, report} & graph[spec] and runner not in graph[report]
    assert {spec, report} <= graph[runner]
    homes = {"load_tune": spec, "parse_param": spec, "objective": spec, "Tune": spec,
             "run_tune": runner, "open_study": runner, "front_text": report,
             "dominates": report, "TuneResult": report, "figure_pareto": report}
    assert {name: getattr(tune, name).__module__ for name in homes} == homes
    assert all(hasattr(tune, name) for name in tune.__all__)
