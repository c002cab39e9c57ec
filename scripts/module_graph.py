#!/usr/bin/env python3
"""The module graph of tessera-core (which module uses which, from `use crate::...`,
`crate::a::b` paths and `super::` in core/src) as a Mermaid-ready edge list; exits 1 when
two modules depend on each other through a cycle.

    scripts/module_graph.py [--level stage|module] [--mermaid]

`stage` (default) groups by pipeline stage (input, loft, gat, tiles, analysis, export, job,
preset, design, error); `module` is per file. The test command runs it on both levels.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "core" / "src"


def module_of(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] in ("mod", "lib"):
        parts = parts[:-1]
    return "::".join(parts) or "lib"


def strip_comments(text: str) -> str:
    text = re.sub(r"//[^\n]*", "", text)
    return re.sub(r"/\*.*?\*/", "", text, flags=re.S)


def edges(level: str) -> dict[str, set[str]]:
    modules = {module_of(p): p for p in SRC.rglob("*.rs") if "bin" not in p.relative_to(SRC).parts}
    names = set(modules)
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        text = strip_comments(path.read_text())
        # Test modules may use anything (they are not part of the library's layering).
        text = text.split("#[cfg(test)]")[0]
        targets = set()
        for m in re.finditer(r"crate::((?:[a-z_0-9]+::)*[a-z_0-9]+)", text):
            segs = m.group(1).split("::")
            for k in range(len(segs), 0, -1):
                cand = "::".join(segs[:k])
                if cand in names:
                    targets.add(cand)
                    break
        for m in re.finditer(r"\bsuper::([a-z_0-9]+)", text):
            parent = name.rsplit("::", 1)[0] if "::" in name else "lib"
            cand = f"{parent}::{m.group(1)}" if parent != "lib" else m.group(1)
            targets.add(cand if cand in names else parent)
        if level == "stage":
            key = name.split("::")[0]
            graph.setdefault(key, set()).update(t.split("::")[0] for t in targets if t.split("::")[0] != key)
        else:
            graph.setdefault(name, set()).update(t for t in targets if t != name)
    return graph


def cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if state.get(m) is None:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if state.get(n) is None:
            found = visit(n)
            if found:
                return found
    return None


def main() -> int:
    level = "module" if "--level" in sys.argv and sys.argv[sys.argv.index("--level") + 1] == "module" else "stage"
    graph = edges(level)
    if "--mermaid" in sys.argv:
        print("graph LR")
        for n in sorted(graph):
            for m in sorted(graph[n]):
                print(f"  {n.replace('::', '_')}[{n}] --> {m.replace('::', '_')}[{m}]")
    else:
        for n in sorted(graph):
            print(f"{n} -> {', '.join(sorted(graph[n])) or '(nothing)'}")
    found = cycle(graph)
    if found:
        print(f"module graph ({level}): cycle {' -> '.join(found)}", file=sys.stderr)
        return 1
    print(f"module graph ({level}): {len(graph)} modules, acyclic")
    return 0


if __name__ == "__main__":
    sys.exit(main())
