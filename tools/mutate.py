"""Mutation check of the per-frame path and the metrics: do the fast tests notice a small bug?

One plausible mutation at a time (a comparison or arithmetic operator swapped, a constant
changed, a term dropped, min/max or and/or swapped, a sign removed) is applied to a copy of the
repository, the tests of that module's package run with ``-x``, and the mutant counts as killed
when they fail (or time out). The kill score is killed / total. Not run in CI: it takes minutes
(docs/DEVELOPING.md says when and how to run it).

    python tools/mutate.py                      # 2 mutants per module, seed 0
    python tools/mutate.py --per-module 4 --seed 1
    python tools/mutate.py --list               # the candidate mutants, nothing run
    python tools/mutate.py --only adapter/refine.py:57:cmp   # one mutant (ids as printed)
    python tools/mutate.py --replace adapter/refine.py "np.maximum(du, 0.0)" "du"  # your own
    python tools/mutate.py --replace-file tools/mutants_issue21.tsv   # issue 21's survivors

The working tree is never modified: mutants live in a temporary copy (``git ls-files``).
Numba functions are compiled once for the copy (NUMBA_CACHE_DIR in the temp folder); a mutant
of a numba module drops the cache entries of that module and of the numba modules importing it,
so its code, and everything inlining it, is really recompiled.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# The per-frame path (every adapter module but the package glue) and the metrics.
MODULE_GLOBS = ("adapter/*.py", "metrics/*.py")
SKIP_MODULES = {"adapter/__init__.py", "adapter/errors.py", "adapter/kernels.py",  # not per frame
                "metrics/__init__.py"}
# Tests run for a mutant of each package, fastest first (-x stops at the first failure).
TESTS = {
    "adapter": ["tests/adapter/test_adapter_stages.py", "tests/adapter/test_paper_rules.py",
                "tests/test_properties.py", "tests/adapter/test_adapter.py"],
    "metrics": ["tests/metrics", "tests/bench/evaluation"],
    "bench": ["tests/bench/probe/test_probe.py", "tests/bench/studies/test_gate.py",
              "tests/bench/evaluation"],  # for --replace mutants of the bench
}
# Slow whole-clip tests left out of the mutation runs (they run in the normal suite).
DESELECT = ("office_clip", "mixamo", "run_perf", "identity_walk",
            "rigidly_moved", "generated_walk", "per_object_delta", "contact_clearance_keeps")

_SWAP_CMP = {ast.Lt: (ast.LtE, "<", "<="), ast.LtE: (ast.Lt, "<=", "<"),
             ast.Gt: (ast.GtE, ">", ">="), ast.GtE: (ast.Gt, ">=", ">"),
             ast.Eq: (ast.NotEq, "==", "!="), ast.NotEq: (ast.Eq, "!=", "==")}
_SWAP_BIN = {ast.Add: ("+", "-"), ast.Sub: ("-", "+"), ast.Mult: ("*", "/"),
             ast.Div: ("/", "*")}
_SWAP_AUG = {ast.Add: ("+=", "-="), ast.Sub: ("-=", "+="), ast.Mult: ("*=", "/="),
             ast.Div: ("/=", "*=")}
_SWAP_NAME = {"min": "max", "max": "min", "minimum": "maximum", "maximum": "minimum",
              "argmin": "argmax", "argmax": "argmin", "any": "all", "all": "any",
              "floor": "ceil", "ceil": "floor", "nanmin": "nanmax", "nanmax": "nanmin"}
_SKIP_KEYWORDS = {"axis", "dtype", "keepdims", "ndmin", "stacklevel"}


@dataclass(frozen=True)
class Mutant:
    """One source edit: bytes [start, end) of ``path`` replaced by ``new``."""

    path: str
    line: int
    kind: str
    start: int
    end: int
    old: str
    new: str

    @property
    def id(self) -> str:
        return f"{self.path}:{self.line}:{self.kind}:{self.start}"

    def describe(self) -> str:
        return f"{self.path}:{self.line} {self.kind}: {self.old!r} -> {self.new!r}"


class _Finder(ast.NodeVisitor):
    """Collects the mutants of one module's source (bytes), skipping what cannot be a bug of
    the method: docstrings, annotations, raise/assert statements, f-strings, config checks."""

    def __init__(self, path: str, src: bytes) -> None:
        self.path, self.src = path, src
        self.starts = [0]
        for i, b in enumerate(src):
            if b == 0x0A:
                self.starts.append(i + 1)
        self.out: list[Mutant] = []

    def _off(self, line: int, col: int) -> int:
        return self.starts[line - 1] + col

    def _span(self, node: ast.AST) -> tuple[int, int]:
        return (self._off(node.lineno, node.col_offset),
                self._off(node.end_lineno, node.end_col_offset))

    def _add(self, node: ast.AST, kind: str, start: int, end: int, new: str) -> None:
        old = self.src[start:end].decode()
        if old != new:
            self.out.append(Mutant(self.path, node.lineno, kind, start, end, old, new))

    def _token(self, node: ast.AST, a: ast.AST, b: ast.AST, tok: str, new: str,
               kind: str) -> None:
        """Replace the operator token ``tok`` found between the end of a and the start of b."""
        lo, hi = self._span(a)[1], self._span(b)[0]
        gap = self.src[lo:hi].decode()
        m = re.search(rf"(?<![<>=!*/+\-]){re.escape(tok)}(?![=*/<>])", gap)
        if m:
            self._add(node, kind, lo + m.start(), lo + m.end(), new)

    # --- skipped subtrees
    def visit_Raise(self, node: ast.Raise) -> None:
        return

    def visit_Assert(self, node: ast.Assert) -> None:
        return

    def visit_JoinedStr(self, node: ast.JoinedStr) -> None:
        return

    def _body(self, body: list[ast.stmt]) -> None:
        for i, st in enumerate(body):
            if i == 0 and isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant) \
                    and isinstance(st.value.value, str):
                continue  # docstring
            self.visit(st)

    def visit_Module(self, node: ast.Module) -> None:
        self._body(node.body)

    def visit_ClassDef(self, node: ast.ClassDef) -> None:
        self._body(node.body)

    def visit_FunctionDef(self, node: ast.FunctionDef) -> None:
        if node.name in ("__post_init__", "__repr__", "from_toml", "replace", "text"):
            return
        for d in node.args.defaults + node.args.kw_defaults:
            if d is not None:
                self.visit(d)
        self._body(node.body)

    visit_AsyncFunctionDef = visit_FunctionDef  # type: ignore[assignment]

    def visit_AnnAssign(self, node: ast.AnnAssign) -> None:
        if node.value is not None:
            self.visit(node.value)

    def visit_keyword(self, node: ast.keyword) -> None:
        if node.arg not in _SKIP_KEYWORDS:
            self.visit(node.value)

    # --- mutations
    def visit_Compare(self, node: ast.Compare) -> None:
        if len(node.ops) == 1 and type(node.ops[0]) in _SWAP_CMP:
            _, tok, new = _SWAP_CMP[type(node.ops[0])]
            self._token(node, node.left, node.comparators[0], tok, new, "cmp")
        self.generic_visit(node)

    def visit_BinOp(self, node: ast.BinOp) -> None:
        strs = any(isinstance(x, ast.JoinedStr) or (isinstance(x, ast.Constant)
                   and isinstance(x.value, str)) for x in (node.left, node.right))
        if type(node.op) in _SWAP_BIN and not strs:
            tok, new = _SWAP_BIN[type(node.op)]
            self._token(node, node.left, node.right, tok, new, "arith")
            if isinstance(node.op, ast.Add | ast.Sub):
                s, e = self._span(node)
                ls, le = self._span(node.left)
                self._add(node, "drop", s, e, self.src[ls:le].decode())
        self.generic_visit(node)

    def visit_AugAssign(self, node: ast.AugAssign) -> None:
        if type(node.op) in _SWAP_AUG:
            tok, new = _SWAP_AUG[type(node.op)]
            self._token(node, node.target, node.value, tok, new, "aug")
        self.generic_visit(node)

    def visit_BoolOp(self, node: ast.BoolOp) -> None:
        tok, new = ("and", "or") if isinstance(node.op, ast.And) else ("or", "and")
        lo, hi = self._span(node.values[0])[1], self._span(node.values[1])[0]
        m = re.search(rf"\b{tok}\b", self.src[lo:hi].decode())
        if m:
            self._add(node, "bool", lo + m.start(), lo + m.end(), new)
        self.generic_visit(node)

    def visit_UnaryOp(self, node: ast.UnaryOp) -> None:
        if isinstance(node.op, ast.USub | ast.Not):
            s, e = self._span(node)
            os_, oe = self._span(node.operand)
            inner = self.src[os_:oe].decode()
            if not isinstance(node.operand, ast.Constant):
                self._add(node, "sign" if isinstance(node.op, ast.USub) else "not", s, e,
                          f"({inner})" if isinstance(node.op, ast.Not) else inner)
        self.generic_visit(node)

    def visit_Constant(self, node: ast.Constant) -> None:
        v = node.value
        if isinstance(v, bool) or not isinstance(v, int | float):
            return
        s, e = self._span(node)
        if isinstance(v, float):
            new = repr(v * 2.0) if v != 0.0 else "0.1"
        else:
            new = str(v + 1)
        self._add(node, "const", s, e, new)

    def visit_Call(self, node: ast.Call) -> None:
        f = node.func
        name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) \
            else None
        if name in _SWAP_NAME:
            s, e = self._span(f)
            self._add(node, "swap", e - len(name), e, _SWAP_NAME[name])
        self.generic_visit(node)


def modules() -> list[str]:
    found = sorted({str(p.relative_to(REPO)) for g in MODULE_GLOBS for p in REPO.glob(g)})
    return [m for m in found if m not in SKIP_MODULES]


def candidates(path: str) -> list[Mutant]:
    src = (REPO / path).read_bytes()
    f = _Finder(path, src)
    f.visit(ast.parse(src))
    return sorted(f.out, key=lambda m: (m.start, m.kind))


def pick(per_module: int, seed: int, only: list[str] | None) -> list[Mutant]:
    chosen = []
    for path in modules():
        cands = candidates(path)
        if only:
            chosen += [m for m in cands if m.id in only or f"{m.path}:{m.line}:{m.kind}" in only]
            continue
        # kinds in turn (shuffled), one random mutant of each: constants, which are most of
        # the candidates, do not crowd out operator swaps and dropped terms
        rng = random.Random(f"{seed}:{path}")
        by_kind: dict[str, list[Mutant]] = {}
        for m in cands:
            by_kind.setdefault(m.kind, []).append(m)
        kinds = sorted(by_kind)
        rng.shuffle(kinds)
        picked: list[Mutant] = []
        while len(picked) < per_module and any(by_kind.values()):
            for k in kinds:
                if by_kind[k] and len(picked) < per_module:
                    picked.append(by_kind[k].pop(rng.randrange(len(by_kind[k]))))
        chosen += sorted(picked, key=lambda m: m.start)
    return chosen


def _numba_dependents(path: str) -> list[str]:
    """Stems of the numba modules whose cache a mutant of ``path`` invalidates."""
    stem = Path(path).stem
    pkg = Path(path).parts[0]
    out = []
    for p in (REPO / pkg).glob("*.py"):
        text = p.read_text()
        if "@njit" in text and (p.stem == stem or f"from {pkg}.{stem} import" in text):
            out.append(p.stem)
    return out


def _pytest(copy: Path, tests: list[str], env: dict[str, str], timeout: float
            ) -> tuple[str, float, str]:
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
           "-k", " and ".join(f"not {d}" for d in DESELECT), *tests]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, cwd=copy, env=env, capture_output=True, text=True,
                           timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - t0, ""
    dt = time.perf_counter() - t0
    failed = re.findall(r"^FAILED (\S+)|^ERROR (\S+)", r.stdout, re.M)
    first = next((a or b for a, b in failed), "")
    return ("survived" if r.returncode == 0 else "killed"), dt, first


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--per-module", type=int, default=2, help="mutants sampled per module")
    ap.add_argument("--seed", type=int, default=0, help="sampling seed")
    ap.add_argument("--only", nargs="*", help="run only these mutant ids (path:line:kind[:offset])")
    ap.add_argument("--replace", nargs=3, action="append", metavar=("PATH", "OLD", "NEW"),
                    help="a hand-written mutant instead of the sampled ones: the first OLD in "
                         "PATH becomes NEW (repeatable)")
    ap.add_argument("--replace-file", type=Path,
                    help="hand-written mutants, one per line: PATH<TAB>OLD<TAB>NEW (# comments)")
    ap.add_argument("--list", action="store_true", help="print the sampled mutants and exit")
    ap.add_argument("--json", type=Path, help="write the results here")
    ap.add_argument("--timeout-factor", type=float, default=3.0,
                    help="a mutant's tests time out after this many times the baseline")
    args = ap.parse_args(argv)

    hand = [tuple(r) for r in args.replace or []]
    if args.replace_file:
        for ln in args.replace_file.read_text().splitlines():
            if ln.strip() and not ln.lstrip().startswith("#"):
                hand.append(tuple(ln.split("\t")))
    chosen = pick(args.per_module, args.seed, args.only) if not hand else []
    for path, old, new in hand:
        src = (REPO / path).read_bytes()
        at = src.find(old.encode())
        if at < 0:
            print(f"{path}: {old!r} not found")
            return 2
        chosen.append(Mutant(path, src[:at].count(b"\n") + 1, "hand", at, at + len(old.encode()),
                             old, new))
    total = sum(len(candidates(p)) for p in modules())
    print(f"{len(chosen)} mutants from {total} candidates in {len(modules())} modules")
    if args.list:
        for m in chosen:
            print(f"  {m.id}  {m.describe()}")
        return 0
    tmp = Path(tempfile.mkdtemp(prefix="avatar-mutate-"))
    try:
        copy = tmp / "repo"
        files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO,
                               capture_output=True, text=True, check=True).stdout.split()
        for f in files:
            if (REPO / f).is_file():
                (copy / f).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(REPO / f, copy / f)
        cache = tmp / "numba-cache"
        env = dict(os.environ, PYTHONPATH=str(copy), PYTHONDONTWRITEBYTECODE="1",
                   NUMBA_CACHE_DIR=str(cache))
        base: dict[str, float] = {}
        for pkg in sorted({m.path.split("/")[0] for m in chosen}):
            status, dt, first = _pytest(copy, TESTS[pkg], env, timeout=3600)
            if status != "survived":
                print(f"baseline tests of {pkg} fail ({first}): fix them first")
                return 2
            base[pkg] = dt
            print(f"baseline {pkg}: {dt:.0f} s")
        results = []
        for i, m in enumerate(chosen, 1):
            target = copy / m.path
            orig, st = target.read_bytes(), target.stat()
            target.write_bytes(orig[:m.start] + m.new.encode() + orig[m.end:])
            menv = env
            deps = _numba_dependents(m.path)
            if deps:  # recompile this module's numba code and everything inlining it
                mcache = tmp / "numba-cache-mutant"
                shutil.copytree(cache, mcache, dirs_exist_ok=False)
                for p in mcache.rglob("*"):
                    if p.is_file() and p.name.split(".")[0] in deps:
                        p.unlink()
                menv = dict(env, NUMBA_CACHE_DIR=str(mcache))
            pkg = m.path.split("/")[0]
            try:
                status, dt, first = _pytest(copy, TESTS[pkg], menv,
                                            timeout=args.timeout_factor * base[pkg] + 120)
            finally:
                target.write_bytes(orig)
                os.utime(target, ns=(st.st_atime_ns, st.st_mtime_ns))
                if deps:
                    shutil.rmtree(tmp / "numba-cache-mutant", ignore_errors=True)
            results.append(dict(asdict(m), id=m.id, status=status, seconds=round(dt, 1),
                                first_failure=first))
            print(f"[{i}/{len(chosen)}] {status.upper():8s} {dt:6.0f} s  {m.describe()}"
                  f"{'  <- ' + first if first else ''}", flush=True)
        killed = sum(r["status"] != "survived" for r in results)
        print(f"kill score: {killed}/{len(results)} "
              f"({100.0 * killed / max(1, len(results)):.0f} %), seed {args.seed}, "
              f"{args.per_module} per module")
        for r in results:
            if r["status"] == "survived":
                print(f"  survived: {r['id']}  {r['old']!r} -> {r['new']!r}")
        if args.json:
            args.json.write_text(json.dumps({"killed": killed, "total": len(results),
                                             "results": results}, indent=1))
        return 0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
