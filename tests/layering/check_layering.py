#!/usr/bin/env python3
"""The layering rules of docs/architecture.md, checked on the code as it is.

  check_layering.py <source_dir> <cxx> [jobs]

1. The folders of include/nodtamp/ form no cycle (an include of a header in folder B from folder A is an edge
   A -> B), and no core header includes the reference world (nodtamp/world/).
2. No generic folder names the reference arm: only robot/, instantiations/ (the explicit instantiations for the
   shipped types) and the umbrella headers may include robot/panda.hpp.
3. Every core header compiles alone (g++ -fsyntax-only) with the core's include path and Eigen only, the component
   headers with their own dependency added, and every world header with the world's include path. A header that
   leans on an include it does not write fails here.
Exit status 0 when all hold; every violation is printed.
"""
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

INCLUDE = re.compile(r'^\s*#\s*include\s*[<"](nodtamp/[^>"]+)[>"]', re.M)
# Component headers: the dependency each needs beyond Eigen (a flag for the compiler, or nothing when the
# dependency's headers are on the default path).
COMPONENTS = {
    "nodtamp/robot/ik_nlopt.hpp": [],           # nlopt.hpp: /usr/include
    "nodtamp/collision/fcl_checker.hpp": [],    # fcl/fcl.h: /usr/include
    "nodtamp/robot/urdf_arm.hpp": [],           # urdf_parser/urdf_parser.h: /usr/include
    "nodtamp/robot/detail/urdf_xml.hpp": [],    # the same
}
UMBRELLAS = {"nodtamp/nodtamp.hpp", "nodtamp/robot.hpp", "nodtamp/se3.hpp", "nodtamp/common.hpp"}


def headers(root):
    out = []
    for dirpath, _, files in os.walk(os.path.join(root, "nodtamp")):
        for f in files:
            if f.endswith(".hpp"):
                out.append(os.path.relpath(os.path.join(dirpath, f), root))
    return sorted(out)


def folder(header):
    parts = header.split("/")
    return parts[1] if len(parts) > 2 else None  # None: a top-level umbrella header


def includes(root, header):
    with open(os.path.join(root, header), encoding="utf-8") as f:
        return INCLUDE.findall(f.read())


def find_cycle(edges):
    state, stack = {}, []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if state.get(nxt) is None:
                cycle = visit(nxt)
                if cycle:
                    return cycle
        state[node] = 2
        stack.pop()
        return None

    for node in sorted(edges):
        if state.get(node) is None:
            cycle = visit(node)
            if cycle:
                return cycle
    return None


def main():
    source, cxx = sys.argv[1], sys.argv[2]
    jobs = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    core_root = os.path.join(source, "include")
    world_root = os.path.join(source, "world", "include")
    problems = []

    core = headers(core_root)
    edges = {}
    for h in core:
        for inc in includes(core_root, h):
            if inc.startswith("nodtamp/world/"):
                problems.append(f"{h} includes the reference world ({inc})")
            if inc == "nodtamp/robot/panda.hpp" and h not in UMBRELLAS and folder(h) not in ("robot", "instantiations"):
                problems.append(f"{h} includes the reference arm ({inc}); generic code must not name the Panda")
            a, b = folder(h), folder(inc)
            if a and b and a != b:
                edges.setdefault(a, set()).add(b)
    cycle = find_cycle(edges)
    if cycle:
        problems.append("folder cycle: " + " -> ".join(cycle))

    eigen = ["-isystem", "/usr/include/eigen3"]
    base = [cxx, "-std=c++20", "-fsyntax-only", "-Wall", "-Wextra", "-Werror", "-x", "c++"]

    def compile_alone(header, include_dirs, extra):
        cmd = base + [f"-I{d}" for d in include_dirs] + eigen + extra + ["-"]
        src = f'#include "{header}"\nint main() {{ return 0; }}\n'
        r = subprocess.run(cmd, input=src, capture_output=True, text=True)
        return header, r.returncode, r.stderr

    work = [(h, [core_root], COMPONENTS.get(h, [])) for h in core]
    work += [(h, [core_root, world_root], []) for h in headers(world_root)]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for header, rc, err in pool.map(lambda w: compile_alone(*w), work):
            if rc != 0:
                problems.append(f"{header} does not compile alone:\n{err[:1500]}")
    print(f"check_layering: {len(core)} core headers, {len(work) - len(core)} world headers, "
          f"{len(edges)} folders with dependencies")
    for p in problems:
        print("check_layering: " + p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
