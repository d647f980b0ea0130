#!/usr/bin/env python3
"""Finds circles of imports between the module files of Rust crates.

Usage: python3 scripts/import-cycles.py crates/*/src web/src

Each argument is one crate's `src/` folder. Its module tree is read from
the crate roots (`lib.rs`, `main.rs`, `bin/*.rs`; each its own crate) by
following `mod x;` to `x.rs` or `x/mod.rs` (or a `#[path = "…"]` beside
it). Files no `mod` reaches, files under a `tests/` folder and modules
declared under `#[cfg(test)]` are not read.

An edge "file A -> file B" means A names an item of B's module through

* a `use` (any visibility) starting with `crate::`, `self::`, `super::` or
  the name of a child module (`use child::X`, as a `pub use` re-export does:
  a parent re-exporting from a child has an edge to the child);
* a path in code starting the same way (`crate::x::f()`, `super::Y`,
  `child::Z`) or with a name a `use` bound (`use crate::a;` then
  `a::f()`), but not `$crate::`, `pub(in crate::…)` or a later segment of
  another path (`std::io`).

A path goes to the deepest module that exists; when that module does not
define the next name but binds it with a `use` (`pub use child::Name`,
`use a::{b, Name}`, `pub use child::*`), the path is followed there, so
`use crate::Thing` where lib.rs only re-exports `Thing` from `a` is an edge
to `a`, not to lib.rs. Inline `mod x { … }` blocks belong to their file.

Not edges: `mod x;` declarations, a `use` that names only a module (the
paths through it are edges; so a parent that only declares and re-exports
is no stop on the way), paths to other crates (also when re-exported),
anything in comments (doc comments included) or string literals, and
items under `#[cfg(test)]` (the `mod tests { … }` blocks).

Prints every strongly connected component of more than one file, with one
reference per edge inside it, and exits 1 if there is any.
"""

import re
import sys
from pathlib import Path

TOKEN = re.compile(r"r#[A-Za-z_]\w*|[A-Za-z_]\w*|::|\S")
CHAR = re.compile(r"'(?:[^'\\\n]|\\(?:[nrt0\\'\"]|x[0-9a-fA-F]{2}|u\{[0-9a-fA-F]+\}))'")
RAW = re.compile(r'b?r(#*)"')
DEFINES = {"struct", "enum", "union", "trait", "type", "fn", "const", "static", "mod"}


def strip(text):
    """Blanks comments and string/char literals, keeping newlines."""
    out, i, n = [], 0, len(text)
    blank = lambda s: re.sub(r"[^\n]", " ", s)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
        elif text.startswith("/*", i):
            j, depth = i + 2, 1
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
        elif (m := RAW.match(text, i)) and (i == 0 or not re.match(r"\w", text[i - 1])):
            end = text.find('"' + m.group(1), m.end())
            j = n if end < 0 else end + 1 + len(m.group(1))
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            j += 1
        elif c == "'" and (m := CHAR.match(text, i)):
            j = m.end()
        else:
            out.append(c)
            i += 1
            continue
        out.append(blank(text[i:j]))
        i = j
    return "".join(out)


def tokens(path):
    text = strip(path.read_text(encoding="utf-8"))
    return [(m.group(), text.count("\n", 0, m.start()) + 1) for m in TOKEN.finditer(text)]


def skip_item(toks, i, closer="}"):
    """The index after the item at `toks[i]`: past its `;`, or the `closer`
    that ends its first bracketed group."""
    depth = 0
    while i < len(toks):
        t = toks[i][0]
        if t in "([{":
            depth += 1
        elif t in ")]}":
            depth -= 1
            if depth == 0 and t == closer:
                return i + 1
        elif t == ";" and depth == 0:
            return i + 1
        i += 1
    return i


def attribute_end(toks, i):
    """If `toks[i]` starts `#[…]`, the index after it, else None."""
    if toks[i][0] == "#" and i + 1 < len(toks) and toks[i + 1][0] == "[":
        return skip_item(toks, i + 1, "]")
    return None


def parse_use(toks, i, prefix, out):
    """Parses a use tree at `toks[i]` into `out` as (segments, name, glob)."""
    segs = list(prefix)
    while i < len(toks):
        t = toks[i][0]
        if t == "{":
            i += 1
            while toks[i][0] != "}":
                i = parse_use(toks, i, segs, out)
                if toks[i][0] == ",":
                    i += 1
            return i + 1
        if t == "*":
            out.append((segs, None, True))
            return i + 1
        segs.append(t)
        i += 1
        if i < len(toks) and toks[i][0] == "::":
            i += 1
            continue
        name = segs[-1] if segs[-1] != "self" else segs[-2]
        segs = segs[:-1] if segs[-1] == "self" else segs
        if i < len(toks) and toks[i][0] == "as":
            name, i = toks[i + 1][0], i + 2
        out.append((segs, None if name == "_" else name, False))
        return i
    return i


class Crate:
    def __init__(self):
        self.files = {}  # module path (tuple) -> file
        self.defined = {}  # module path -> names of items defined there
        # A path as written: (module path where it is, its segments).
        self.binds = {}  # module path -> {name bound by a `use`: path}
        self.globs = {}  # module path -> [path of a `use …::*`]
        self.inline = set()  # inline `mod x { … }` module paths
        self.refs = []  # (file, line, path, whether a glob)

    def load(self, src, root):
        self.src = src
        self.read_file(root, (), src)

    def read_file(self, path, mod, mod_dir):
        toks = tokens(path)
        if [t for t, _ in toks[:8]] == ["#", "!", "[", "cfg", "(", "test", ")", "]"]:
            return
        self.files[mod] = path
        scope = []  # one entry per open brace: an inline module's name, or None
        cur = lambda: mod + tuple(s for s in scope if s)
        i, pending_path = 0, None
        while i < len(toks):
            t, line = toks[i]
            end = attribute_end(toks, i)
            if end is not None:
                attr = [x[0] for x in toks[i + 2 : end - 1]]
                if attr == ["cfg", "(", "test", ")"]:
                    while (e := attribute_end(toks, end)) is not None:
                        end = e
                    i = skip_item(toks, end)
                    continue
                if attr[:2] == ["path", "="]:
                    # The literal was blanked; read it back from the source.
                    src = path.read_text(encoding="utf-8").splitlines()[line - 1]
                    found = re.search(r'path\s*=\s*"([^"]+)"', src)
                    pending_path = found and found.group(1)
                i = end
                continue
            prev = toks[i - 1][0] if i else ""
            nxt = toks[i + 1][0] if i + 1 < len(toks) else ""
            if t == "{":
                scope.append(toks[i - 1][0] if i > 1 and toks[i - 2][0] == "mod" else None)
                if scope[-1]:
                    self.inline.add(cur())
            elif t == "}":
                scope and scope.pop()
            elif t == "mod" and nxt.isidentifier() and i + 2 < len(toks) and toks[i + 2][0] == ";":
                inline_dir = mod_dir / "/".join(s for s in scope if s)
                self.declare(path, cur() + (nxt,), inline_dir, pending_path)
            elif t in DEFINES | {"macro_rules"} and prev != "'" and None not in scope:
                name = toks[i + 2][0] if t == "macro_rules" else nxt
                self.defined.setdefault(cur(), set()).add(name)
            elif t == "use" and prev != "::":
                trees = []
                i = parse_use(toks, i + 1, [], trees)
                for segs, name, glob in trees:
                    self.refs.append((path, line, (cur(), segs), glob))
                    if glob:
                        self.globs.setdefault(cur(), []).append((cur(), segs))
                    elif name:
                        self.binds.setdefault(cur(), {})[name] = (cur(), segs)
                continue
            elif (
                nxt == "::"
                and t.isidentifier()
                and prev not in ("::", "$", ".")  # not a later segment, nor `$crate`
                and not (prev == "in" and toks[i - 2][0] == "(")  # `pub(in …)`
            ):
                j, segs = i, []
                while j < len(toks) and toks[j][0].isidentifier():
                    segs.append(toks[j][0])
                    if j + 1 < len(toks) and toks[j + 1][0] == "::":
                        j += 2
                    else:
                        break
                self.refs.append((path, line, (cur(), segs), False))
                i = j + 1
                continue
            if t in ";{}":
                pending_path = None
            i += 1

    def declare(self, parent_file, mod, mod_dir, path_attr):
        if path_attr:
            candidates = [parent_file.parent / path_attr]
        else:
            candidates = [mod_dir / f"{mod[-1]}.rs", mod_dir / mod[-1] / "mod.rs"]
        for c in candidates:
            if c.is_file() and "tests" not in c.parts[len(self.src.parts):]:
                here = c.parent if c.name == "mod.rs" or path_attr else c.parent / c.stem
                self.read_file(c, mod, here)
                return

    def is_module(self, mod):
        return mod in self.files or mod in self.inline

    def absolute(self, where, hops=0):
        """The crate-absolute path of a path as written, or None for another
        crate's."""
        cur, segs = where
        if not segs or hops > 20:
            return None
        if segs[0] == "crate":
            return tuple(segs[1:])
        if segs[0] == "self":
            return cur + tuple(segs[1:])
        if segs[0] == "super":
            k = 0
            while k < len(segs) and segs[k] == "super":
                k += 1
            return cur[: len(cur) - k] + tuple(segs[k:])
        if self.is_module(cur + (segs[0],)):  # a child module, by its name
            return cur + tuple(segs)
        if segs[0] in self.binds.get(cur, {}):  # a name a `use` bound
            base = self.absolute(self.binds[cur][segs[0]], hops + 1)
            return None if base is None else base + tuple(segs[1:])
        return None

    def resolve(self, target, hops=0):
        """The module defining what `target` names, following `use`
        bindings, and the rest of the path inside it (None: another
        crate's)."""
        k = len(target)
        while k and not self.is_module(target[:k]):
            k -= 1
        mod, rest = target[:k], target[k:]
        if rest and hops < 20 and rest[0] not in self.defined.get(mod, ()):
            if rest[0] in self.binds.get(mod, {}):
                bound = self.absolute(self.binds[mod][rest[0]])
                return bound and self.resolve(bound + rest[1:], hops + 1)
            globs = [g for g in map(self.absolute, self.globs.get(mod, [])) if g is not None]
            for g in globs:
                if rest[0] in self.defined.get(g, ()) or rest[0] in self.binds.get(g, {}):
                    return self.resolve(g + rest, hops + 1)
            if len(globs) == 1:
                return self.resolve(globs[0] + rest, hops + 1)
        return mod, rest

    def edges(self):
        """{(file, file it refers to): (line, path as written)}, first each."""
        out = {}
        for path, line, where, glob in self.refs:
            target = self.absolute(where)
            found = target is not None and self.resolve(target)
            if not found or not (found[1] or glob):
                continue  # another crate's, or only a module's name
            mod = found[0]
            while mod not in self.files:
                mod = mod[:-1]  # an inline module: its file
            if self.files[mod] != path:
                text = "::".join(where[1] + ["*"] * glob)
                out.setdefault((path, self.files[mod]), (line, text))
        return out


def tarjan(graph):
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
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
            out.append(comp)

    sys.setrecursionlimit(10000)
    for v in list(graph):
        if v not in index:
            visit(v)
    return out


def main(dirs):
    found = 0
    for d in map(Path, dirs):
        roots = [d / "lib.rs", d / "main.rs", *sorted(d.glob("bin/*.rs"))]
        for root in filter(Path.is_file, roots):
            crate = Crate()
            crate.load(d, root)
            edges = crate.edges()
            graph = {}
            for a, b in edges:
                graph.setdefault(a, []).append(b)
            for comp in tarjan(graph):
                if len(comp) < 2:
                    continue
                found += 1
                members = set(comp)
                print(f"cycle in {root}: " + " ".join(sorted(map(str, comp))))
                by_place = sorted(edges.items(), key=lambda e: (str(e[0][0]), e[1][0]))
                for (a, b), (line, text) in by_place:
                    if a in members and b in members:
                        print(f"  {a}:{line} -> {b}  ({text})")
    return 1 if found else 0


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1:]))
