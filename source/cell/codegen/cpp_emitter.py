"""Emits vectorizable C++ kernels from the flat equation system of a model.

Every kernel is one loop over a batch of cells whose states are stored as
structure of arrays (state k of cell c at y[k * ld + c]).  Inside the loop
there are no branches (piecewise becomes selects between precomputed values),
every repeated subexpression is computed once, and everything that depends
only on parameters, constants and time is hoisted in front of the loop.
"""

import math
import re

import expression as ex


def cpp_number(v):
    if math.isnan(v):
        return "std::numeric_limits<double>::quiet_NaN()"
    if math.isinf(v):
        return ("-" if v < 0 else "") + "std::numeric_limits<double>::infinity()"
    s = repr(float(v))
    return s if ("." in s or "e" in s) else s + ".0"


def identifier(qualified):
    return "v_" + re.sub(r"[^A-Za-z0-9_]", "_", qualified.replace("/", "__"))


def _size(e):
    kind = e[0]
    if kind in ("num", "var"):
        return 1
    return 1 + sum(_size(c) for c in _children(e))


def _children(e):
    kind = e[0]
    if kind in ("add", "mul", "and", "or"):
        return list(e[1])
    if kind in ("div", "pow"):
        return [e[1], e[2]]
    if kind in ("neg", "not"):
        return [e[1]]
    if kind == "call":
        return list(e[2])
    if kind == "cmp":
        return [e[2], e[3]]
    if kind == "pw":
        out = []
        for v, c in e[1]:
            out += [v, c]
        if e[2] is not None:
            out.append(e[2])
        return out
    return []


class System:
    """The model reduced to what the kernels need, with roles applied.

    kinds[name] is one of 'state', 'input', 'parameter', 'time', 'algebraic'.
    defs[name] is the tree of an algebraic variable (constants are folded in).
    """

    def __init__(self, model, inputs, parameters):
        self.model = model
        self.states = list(model.states)
        self.inputs = list(inputs)  # canonical names replaced by per-cell inputs
        self.parameters = list(parameters)  # canonical names read from p[]
        self.kinds = {s: "state" for s in self.states}
        for i in self.inputs:
            self.kinds[i] = "input"
        for p in self.parameters:
            if p not in model.constants:
                raise ex.CellMLError(f"{model.filename}: '{p}' is listed as a parameter, "
                                     "but it is not a constant of the model")
            self.kinds[p] = "parameter"
        self.kinds[model.time] = "time"
        # Inputs replace constants too (a stimulus that the file sets to 0).
        folded = {c: ex.num(v) for c, v in model.constants.items()
                  if c not in self.parameters and c not in self.inputs}
        self.defs = {}
        for a, tree in model.algebraic.items():
            if a in self.inputs:
                continue
            self.kinds[a] = "algebraic"
            self.defs[a] = ex.substitute(tree, folded)
        self.rhs = {s: ex.substitute(model.rhs[s], folded) for s in self.states}
        self._deps = {a: ex.variables_of(t) for a, t in self.defs.items()}
        self._check_cycles()

    def _check_cycles(self):
        state = {}

        def visit(a, path):
            if state.get(a) == 2:
                return
            if state.get(a) == 1:
                cycle = path[path.index(a):] + [a]
                raise ex.CellMLError(f"{self.model.filename}: algebraic loop: {' -> '.join(cycle)}")
            state[a] = 1
            for d in self._deps.get(a, ()):
                if d in self.defs:
                    visit(d, path + [a])
            state[a] = 2

        for a in self.defs:
            visit(a, [])

    def depends_on(self, name, targets, memo):
        """Whether variable `name` depends (transitively) on any of `targets`."""
        if name in targets:
            return True
        if name not in self.defs:
            return False
        if name in memo:
            return memo[name]
        memo[name] = any(self.depends_on(d, targets, memo) for d in self._deps[name])
        return memo[name]

    def jacobian(self, entries):
        """Trees of d f_r / d s for the (row r, column s) state pairs in
        `entries`, with the chain rule carried through algebraic variables by
        generated temporaries (shared by all rows of a column). Returns the
        trees by pair and the temporaries' definitions."""
        extra = {}
        result = {}
        columns = {}
        for r, s in entries:
            columns.setdefault(s, []).append(r)
        for s, rows in columns.items():
            memo = {}
            dnames = {}

            def dvar(v, s=s, memo=memo, dnames=dnames):
                if v not in self.defs or not self.depends_on(v, {s}, memo):
                    return ex.NUM_ZERO
                if v not in dnames:
                    name = f"d_{v}_d_{s}"
                    dnames[v] = name
                    extra[name] = ex.derivative(self.defs[v], s, dvar)
                return ("var", dnames[v])

            for r in rows:
                result[(r, s)] = ex.derivative(self.rhs[r], s, dvar)
        return result, extra

    def diagonal_jacobian(self):
        """Trees of d f_s / d s for every state s."""
        entries, extra = self.jacobian([(s, s) for s in self.states])
        return {s: entries[(s, s)] for s in self.states}, extra


class KernelWriter:
    """Writes one kernel: a list of assignments `out[k * ld + c] = tree`."""

    def __init__(self, system, extra_defs=None):
        self.sys = system
        self.defs = dict(system.defs)
        if extra_defs:
            self.defs.update(extra_defs)
        self.deps = {a: ex.variables_of(t) for a, t in self.defs.items()}

    def _invariant(self, name, memo):
        kind = self.sys.kinds.get(name, "algebraic")
        if kind in ("state", "input"):
            return False
        if kind in ("parameter", "time"):
            return True
        if name in memo:
            return memo[name]
        memo[name] = all(self._invariant(d, memo) for d in self.deps[name])
        return memo[name]

    def _order(self, roots):
        order, seen = [], set()

        def visit(a):
            if a in seen or a not in self.defs:
                return
            seen.add(a)
            for d in sorted(self.deps[a]):
                visit(d)
            order.append(a)

        for r in roots:
            visit(r)
        return order

    def write(self, signature, targets):
        """targets: list of (output expression string, tree)."""
        roots = set()
        for _, tree in targets:
            roots |= ex.variables_of(tree)
        order = self._order(sorted(roots))
        memo = {}
        hoisted = [a for a in order if self._invariant(a, memo)]
        looped = [a for a in order if not self._invariant(a, memo)]
        names = {}
        for s in self.sys.states:
            names[s] = identifier(s)
        for i in self.sys.inputs:
            names[i] = identifier(i)
        for p in self.sys.parameters:
            names[p] = identifier(p)
        names[self.sys.model.time] = "t"
        for a in order:
            names[a] = identifier(a)

        # counts of subtrees in the loop body decide common subexpressions
        counts = {}

        def count(e):
            if e[0] in ("num", "var"):
                return
            counts[e] = counts.get(e, 0) + 1
            if counts[e] == 1:
                for c in _children(e):
                    count(c)

        loop_trees = [self.defs[a] for a in looped] + [t for _, t in targets]
        for t in loop_trees:
            count(t)

        def tree_invariant(e):
            return all(self._invariant(v, memo) if v in self.defs else
                       self.sys.kinds.get(v) in ("parameter", "time")
                       for v in ex.variables_of(e))

        pre, body = [], []
        temps = {}

        def bind(e, code, sink, prefix):
            """Binds `code` (the value of tree e) to a new named temporary."""
            name = f"{prefix}{len(temps)}"
            ctype = "bool" if e[0] in ("cmp", "and", "or", "not") else "double"
            sink.append(f"const {ctype} {name} = {code};")
            temps[e] = name
            return name

        def emit(e, sink, in_loop):
            kind = e[0]
            if kind == "num":
                return cpp_number(e[1])
            if kind == "var":
                return names[e[1]]
            if e in temps:
                return temps[e]
            if in_loop and tree_invariant(e) and _size(e) > 1:
                return bind(e, render(e, pre, False), pre, "h")
            code = render(e, sink, in_loop)
            if in_loop and counts.get(e, 0) > 1 and kind != "neg":
                return bind(e, code, sink, "t")
            return code

        def render(e, sink, in_loop):
            kind = e[0]
            r = lambda x: emit(x, sink, in_loop)
            if kind == "add":
                parts = []
                for i, a in enumerate(e[1]):
                    if a[0] == "neg":
                        parts.append(("-", r(a[1])))
                    else:
                        parts.append(("+", r(a)))
                s = parts[0][1] if parts[0][0] == "+" else "-" + parts[0][1]
                for sign, p in parts[1:]:
                    s += f" {sign} {p}"
                return f"({s})"
            if kind == "mul":
                return "(" + " * ".join(r(a) for a in e[1]) + ")"
            if kind == "div":
                return f"({r(e[1])} / {r(e[2])})"
            if kind == "neg":
                return f"(-{r(e[1])})"
            if kind == "pow":
                base, exponent = e[1], e[2]
                if ex.is_num(exponent):
                    n = exponent[1]
                    if n == int(n) and 2 <= abs(n) <= 4:
                        b = r(base)
                        if base[0] not in ("num", "var") and base not in temps and in_loop:
                            b = bind(base, b, sink, "t")
                        prod = "(" + " * ".join([b] * int(abs(n))) + ")"
                        return prod if n > 0 else f"(1.0 / {prod})"
                    if n == 0.5:
                        return f"std::sqrt({r(base)})"
                    if n == -1.0:
                        return f"(1.0 / {r(base)})"
                return f"std::pow({r(base)}, {r(exponent)})"
            if kind == "call":
                # exp is myocem's inline kernel_exp (generated_model.h), the
                # others glibc's (vectorized through libmvec).
                f = "myocem::cell::kernel_exp" if e[1] == "exp" else "std::" + e[1]
                return f"{f}(" + ", ".join(r(a) for a in e[2]) + ")"
            if kind == "cmp":
                return f"({r(e[2])} {e[1]} {r(e[3])})"
            if kind in ("and", "or"):
                op = " && " if kind == "and" else " || "
                return "(" + op.join(r(a) for a in e[1]) + ")"
            if kind == "not":
                return f"(!{r(e[1])})"
            if kind == "pw":
                # Branch-free: every value and condition is evaluated, then selected.
                other = e[2] if e[2] is not None else ex.num(math.nan)
                s = value_temp(other, sink, in_loop)
                for value, cond in reversed(e[1]):
                    s = f"({value_temp(cond, sink, in_loop)} ? {value_temp(value, sink, in_loop)} : {s})"
                return s
            raise ValueError(kind)

        def value_temp(e, sink, in_loop):
            code = emit(e, sink, in_loop)
            if e[0] in ("num", "var") or not in_loop or e in temps:
                return code
            return bind(e, code, sink, "t")

        for a in hoisted:
            pre.append(f"const double {names[a]} = {emit(self.defs[a], pre, False)};")
        for a in looped:
            code = emit(self.defs[a], body, True)
            body.append(f"const double {names[a]} = {code};")
        assigns = []
        for out, tree in targets:
            code = emit(tree, body, True)
            assigns.append(f"{out} = {code};")
        body += assigns

        lines = [signature, "{"]
        for k, p in enumerate(self.sys.parameters):
            lines.append(f"  [[maybe_unused]] const double {names[p]} = parameters[{k}];")
        lines.append("  (void)t;")
        lines += ["  " + l for l in pre]
        lines.append("#pragma omp simd")
        lines.append("  for (std::size_t c = 0; c < n_cells; ++c)")
        lines.append("  {")
        for k, s in enumerate(self.sys.states):
            lines.append(f"    [[maybe_unused]] const double {names[s]} = y[{k} * ld + c];")
        for k, i in enumerate(self.sys.inputs):
            lines.append(f"    [[maybe_unused]] const double {names[i]} = inputs[{k} * ld + c];")
        lines += ["    " + l for l in body]
        lines.append("  }")
        lines.append("}")
        return "\n".join(lines)
