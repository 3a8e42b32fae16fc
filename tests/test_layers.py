"""The package's imports run one way: each module imports only from its own layer or those below,
and no modules import each other in a circle, so a newcomer can read it from the bottom up (the
scene format before the core, the core before the schemes and boundary models that plug into it,
those before the commands). Imports inside functions count as well."""

import ast
from pathlib import Path

ROOT = Path(__file__).parents[1]
# lowest first; a module belongs to the first layer with a prefix of its name
LAYERS = (
    ("base", ("warpsph.errors", "warpsph.registry", "warpsph.atomic", "warpsph.kernels", "warpsph.reference",
              "warpsph.device", "warpsph.__init__")),
    ("forces", ("warpsph.forces",)),
    ("scene", ("warpsph.config", "warpsph.meshes", "warpsph.shapes", "warpsph.reader", "warpsph.paths",
               "warpsph.timestep", "warpsph.geometry", "warpsph.color", "warpsph.scene_format")),
    ("core", ("warpsph.core",)),
    ("models", ("warpsph.boundaries", "warpsph.schemes")),
    ("product", ("warpsph.",)),
)  # fmt: skip


def module_name(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts)


def layer(module: str) -> int:
    return next(k for k, (_, prefixes) in enumerate(LAYERS) if module.startswith(prefixes))


def imports() -> dict[str, set[str]]:
    """Module → the warpsph modules it imports (``from a import b`` is a.b where that is a module)."""
    modules = {module_name(p): p for p in (ROOT / "warpsph").rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + [base]).rstrip(".")
                for a in node.names:
                    full = f"{base}.{a.name}"
                    found.add(full if full in modules or f"{full}.__init__" in modules else base)
        graph[name] = {m if m in modules else f"{m}.__init__" for m in found if m.startswith("warpsph")}
        graph[name] = {m for m in graph[name] if m in modules and m != name}
    return graph


def test_every_import_stays_in_its_layer_or_goes_down():
    upward = [
        f"{a} ({LAYERS[layer(a)][0]}) imports {b} ({LAYERS[layer(b)][0]})"
        for a, targets in sorted(imports().items())
        for b in sorted(targets)
        if layer(b) > layer(a)
    ]
    assert not upward, "\n".join(upward)


def test_no_modules_import_each_other_in_a_circle():
    graph = imports()
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, circles


def test_the_core_names_no_scheme_and_no_boundary_model():
    core = {a: t for a, t in imports().items() if a.startswith("warpsph.core")}
    named = {
        a: sorted(m for m in t if m.startswith(("warpsph.schemes", "warpsph.boundaries"))) for a, t in core.items()
    }
    assert not any(named.values()), named
