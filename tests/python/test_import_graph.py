"""The package's import graph, every import statement counted (those inside functions too): no module
imports itself through others, so every module can be read, tested and replaced from the bottom up."""
import ast
import pathlib

import dualarm_vdc

PKG = pathlib.Path(dualarm_vdc.__file__).resolve().parent
NAME = "dualarm_vdc"


def module_name(path: pathlib.Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def graph() -> dict[str, set[str]]:
    mods = {module_name(p): p for p in PKG.rglob("*.py")}
    g = {m: set() for m in mods}
    for m, p in mods.items():
        pkg = m if p.name == "__init__.py" else m.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(p.read_text(), str(p))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")
                    base = base[:len(base) - (node.level - 1)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                # `from . import x` names a module x when there is one; otherwise the module itself
                targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in mods else mod for a in node.names]
            for t in targets:
                while t and t not in mods and "." in t:
                    t = t.rsplit(".", 1)[0]
                if t in mods and t != m and t.startswith(NAME):
                    g[m].add(t)
    return g


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, n = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def test_the_graph_sees_imports_inside_functions():
    g = graph()
    assert "dualarm_vdc.model.spatial_run" in g["dualarm_vdc.verify.spatial_check"]   # imported inside compare_mujoco
    assert "dualarm_vdc.core.paths" in g["dualarm_vdc.core.lib"]


def test_the_detector_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    found = cycles(graph())
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


# the subpackages from the bottom up: each imports only from itself and those before it (docs/guide.md)
LAYERS = ["core", "links", "model", "verify", "jobs", "franka", "sweeps", "target", "perf", "suites"]


def layer(module: str) -> int:
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 2 else len(LAYERS)   # the top level (cli) sits above all


def test_every_module_is_in_a_subpackage_of_the_layers():
    loose = [m for m in graph() if m.count(".") == 1 and m.split(".")[1] not in LAYERS + ["cli"]]
    assert not loose, f"modules outside the subpackages: {loose}"


def test_the_subpackages_are_layered():
    up = [f"{m} -> {t}" for m, ts in graph().items() for t in ts if layer(t) > layer(m)]
    assert not up, "imports upward through the layers: " + "; ".join(sorted(up))


def test_the_layer_check_sees_an_upward_import():
    assert layer("dualarm_vdc.core.paths") < layer("dualarm_vdc.jobs.run") < layer("dualarm_vdc.cli")
