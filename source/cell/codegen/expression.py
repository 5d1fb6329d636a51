"""Expression trees for the CellML code generator.

Trees are nested tuples so that equal subtrees compare and hash equal, which
is what common-subexpression elimination needs:

  ('num', value)                 a number
  ('var', name)                  a canonical variable (or generated temporary)
  ('add', (a, b, ...))           sum
  ('mul', (a, b, ...))           product
  ('div', a, b)                  quotient
  ('neg', a)                     negation
  ('pow', a, b)                  power
  ('call', f, (a, ...))          exp, log, sqrt, fabs, floor, ceil, sin, ... (C names)
  ('cmp', op, a, b)              op in <, <=, >, >=, ==, !=
  ('and', (..)) ('or', (..)) ('not', a)
  ('pw', ((value, cond), ...), otherwise)   piecewise (otherwise may be None)
"""

import math
from cellml_model import CellMLError, MATHML_NS, _local

_FUNCTIONS = {
    "exp": "exp", "ln": "log", "abs": "fabs", "floor": "floor", "ceiling": "ceil",
    "sin": "sin", "cos": "cos", "tan": "tan", "arcsin": "asin", "arccos": "acos",
    "arctan": "atan", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh",
}
_COMPARISONS = {"lt": "<", "leq": "<=", "gt": ">", "geq": ">=", "eq": "==", "neq": "!="}

NUM_ZERO = ("num", 0.0)
NUM_ONE = ("num", 1.0)


def num(v):
    return ("num", float(v))


# ------------------------------------------------------------- parsing ----

def parse_mathml(element, cname, model):
    """Parse one MathML element of component `cname` into a tree."""
    tag = _local(element.tag)
    where = f"{model.filename}: component '{cname}'"
    if tag == "ci":
        name = (element.text or "").strip()
        canonical, scale = model.lookup(cname, name)
        v = ("var", canonical)
        return v if scale == 1.0 else mul(v, num(scale))
    if tag == "cn":
        return num(_parse_cn(element, where))
    if tag in ("pi",):
        return num(math.pi)
    if tag == "exponentiale":
        return num(math.e)
    if tag == "true":
        return num(1.0)
    if tag == "false":
        return num(0.0)
    if tag == "infinity":
        return num(math.inf)
    if tag == "notanumber":
        return num(math.nan)
    if tag == "piecewise":
        pieces, otherwise = [], None
        for child in element:
            ctag = _local(child.tag)
            if ctag == "piece":
                parts = list(child)
                if len(parts) != 2:
                    raise CellMLError(f"{where}: <piece> needs a value and a condition")
                pieces.append((parse_mathml(parts[0], cname, model), parse_mathml(parts[1], cname, model)))
            elif ctag == "otherwise":
                parts = list(child)
                if len(parts) != 1:
                    raise CellMLError(f"{where}: <otherwise> needs exactly one value")
                otherwise = parse_mathml(parts[0], cname, model)
            else:
                raise CellMLError(f"{where}: unexpected <{ctag}> in <piecewise>")
        return piecewise(tuple(pieces), otherwise)
    if tag != "apply":
        raise CellMLError(f"{where}: MathML element <{tag}> is not supported")
    kids = list(element)
    if not kids:
        raise CellMLError(f"{where}: empty <apply>")
    op = _local(kids[0].tag)
    qualifiers = {_local(k.tag): k for k in kids[1:] if _local(k.tag) in ("degree", "logbase", "bvar")}
    args = [parse_mathml(k, cname, model) for k in kids[1:]
            if _local(k.tag) not in ("degree", "logbase", "bvar")]

    def need(n):
        if len(args) != n:
            raise CellMLError(f"{where}: <{op}> takes {n} argument(s), got {len(args)}")

    if op == "plus":
        return add(*args) if args else NUM_ZERO
    if op == "minus":
        if len(args) == 1:
            return neg(args[0])
        need(2)
        return sub(args[0], args[1])
    if op == "times":
        return mul(*args)
    if op == "divide":
        need(2)
        return div(args[0], args[1])
    if op == "power":
        need(2)
        return power(args[0], args[1])
    if op == "root":
        need(1)
        if "degree" in qualifiers:
            d = parse_mathml(list(qualifiers["degree"])[0], cname, model)
            return power(args[0], div(NUM_ONE, d))
        return call("sqrt", args[0])
    if op == "log":
        need(1)
        if "logbase" in qualifiers:
            b = parse_mathml(list(qualifiers["logbase"])[0], cname, model)
            return div(call("log", args[0]), call("log", b))
        return call("log10", args[0])
    if op in _FUNCTIONS:
        need(1)
        return call(_FUNCTIONS[op], args[0])
    if op in _COMPARISONS:
        need(2)
        return ("cmp", _COMPARISONS[op], args[0], args[1])
    if op in ("and", "or"):
        return (op, tuple(args))
    if op == "not":
        need(1)
        return ("not", args[0])
    if op in ("min", "max"):
        if len(args) < 1:
            raise CellMLError(f"{where}: <{op}> needs arguments")
        r = args[0]
        for a in args[1:]:
            r = ("call", "f" + op, (r, a))
        return r
    if op == "rem":
        need(2)
        return ("call", "fmod", (args[0], args[1]))
    raise CellMLError(f"{where}: MathML operator <{op}> is not supported")


def _parse_cn(element, where):
    kind = element.get("type", "real")
    parts = [element.text or ""] + [(s.tail or "") for s in element if _local(s.tag) == "sep"]
    try:
        if kind == "e-notation":
            return float(parts[0].strip()) * 10.0 ** float(parts[1].strip())
        if kind in ("real", "integer"):
            return float(parts[0].strip())
        if kind == "rational":
            return float(parts[0].strip()) / float(parts[1].strip())
    except (ValueError, IndexError, OverflowError, ZeroDivisionError):
        pass
    raise CellMLError(f"{where}: cannot read number <cn type='{kind}'>{''.join(parts).strip()}</cn>")


# ------------------------------------------------ constructors, folding ----

def is_num(e, value=None):
    return e[0] == "num" and (value is None or e[1] == value)


def add(*terms):
    flat, const = [], 0.0
    for t in terms:
        if t[0] == "add":
            for u in t[1]:
                if is_num(u):
                    const += u[1]
                else:
                    flat.append(u)
        elif is_num(t):
            const += t[1]
        else:
            flat.append(t)
    if const != 0.0 or not flat:
        flat.append(num(const))
    return flat[0] if len(flat) == 1 else ("add", tuple(flat))


def mul(*factors):
    flat, const = [], 1.0
    for f in factors:
        if f[0] == "mul":
            for u in f[1]:
                if is_num(u):
                    const *= u[1]
                else:
                    flat.append(u)
        elif is_num(f):
            const *= f[1]
        else:
            flat.append(f)
    if const == 0.0:
        return NUM_ZERO
    if const == -1.0 and flat:
        return neg(flat[0] if len(flat) == 1 else ("mul", tuple(flat)))
    if const != 1.0 or not flat:
        flat.insert(0, num(const))
    return flat[0] if len(flat) == 1 else ("mul", tuple(flat))


def neg(a):
    if is_num(a):
        return num(-a[1])
    if a[0] == "neg":
        return a[1]
    return ("neg", a)


def sub(a, b):
    if is_num(b, 0.0):
        return a
    if is_num(a) and is_num(b):
        return num(a[1] - b[1])
    if is_num(a, 0.0):
        return neg(b)
    return add(a, neg(b))


def div(a, b):
    if is_num(b, 1.0):
        return a
    if is_num(a, 0.0):
        return NUM_ZERO
    if is_num(a) and is_num(b) and b[1] != 0.0:
        folded = _folded(lambda: a[1] / b[1])
        if folded is not None:
            return folded
    if is_num(b) and b[1] != 0.0:
        inverse = _folded(lambda: 1.0 / b[1])
        if inverse is not None:
            return mul(inverse, a)
    return ("div", a, b)


def power(a, b):
    if is_num(b, 1.0):
        return a
    if is_num(b, 0.0):
        return NUM_ONE
    if is_num(a) and is_num(b):
        folded = _folded(lambda: a[1] ** b[1])
        if folded is not None:
            return folded
    return ("pow", a, b)


def call(f, a):
    if is_num(a) and f in ("exp", "log", "sqrt", "fabs", "log10"):
        folded = _folded(lambda: getattr(math, f)(a[1]))
        if folded is not None:
            return folded
    return ("call", f, (a,))


def _folded(compute):
    """num() of a constant folded in Python, or None where Python's
    arithmetic stops but C's goes on (overflow, a pole, a domain error, a
    complex power): the expression is then left to the compiled code, which
    gives inf or NaN as C does."""
    try:
        value = compute()
    except (OverflowError, ZeroDivisionError, ValueError):
        return None
    return num(value) if isinstance(value, float) else None


def piecewise(pieces, otherwise):
    kept = []
    for value, cond in pieces:
        if is_num(cond):
            if cond[1] != 0.0:
                return value if not kept else ("pw", tuple(kept), value)
            continue
        kept.append((value, cond))
    if not kept:
        return otherwise if otherwise is not None else num(math.nan)
    if otherwise is not None and all(value == otherwise for value, _ in kept):
        return otherwise  # the same value whatever the conditions (derivatives of steps)
    return ("pw", tuple(kept), otherwise)


# --------------------------------------------------------------- queries ----

def variables_of(e, out=None):
    """Set of variable names that appear in tree e."""
    if out is None:
        out = set()
    kind = e[0]
    if kind == "var":
        out.add(e[1])
    elif kind in ("add", "mul", "and", "or"):
        for a in e[1]:
            variables_of(a, out)
    elif kind in ("div", "pow"):
        variables_of(e[1], out)
        variables_of(e[2], out)
    elif kind in ("neg", "not"):
        variables_of(e[1], out)
    elif kind == "call":
        for a in e[2]:
            variables_of(a, out)
    elif kind == "cmp":
        variables_of(e[2], out)
        variables_of(e[3], out)
    elif kind == "pw":
        for v, c in e[1]:
            variables_of(v, out)
            variables_of(c, out)
        if e[2] is not None:
            variables_of(e[2], out)
    return out


def substitute(e, values):
    """Replace variables by trees (values: name -> tree), folding as it goes."""
    kind = e[0]
    if kind == "num":
        return e
    if kind == "var":
        return values.get(e[1], e)
    if kind == "add":
        return add(*[substitute(a, values) for a in e[1]])
    if kind == "mul":
        return mul(*[substitute(a, values) for a in e[1]])
    if kind == "div":
        return div(substitute(e[1], values), substitute(e[2], values))
    if kind == "pow":
        return power(substitute(e[1], values), substitute(e[2], values))
    if kind == "neg":
        return neg(substitute(e[1], values))
    if kind == "call":
        args = tuple(substitute(a, values) for a in e[2])
        return call(e[1], args[0]) if len(args) == 1 else ("call", e[1], args)
    if kind == "cmp":
        a, b = substitute(e[2], values), substitute(e[3], values)
        if is_num(a) and is_num(b):
            return num(float(eval(f"{a[1]!r} {e[1]} {b[1]!r}")))
        return ("cmp", e[1], a, b)
    if kind in ("and", "or"):
        args = [substitute(a, values) for a in e[1]]
        if kind == "and":
            if any(is_num(a, 0.0) for a in args):
                return NUM_ZERO
            args = [a for a in args if not is_num(a)]
            return NUM_ONE if not args else (args[0] if len(args) == 1 else ("and", tuple(args)))
        if any(is_num(a) and a[1] != 0.0 for a in args):
            return NUM_ONE
        args = [a for a in args if not is_num(a)]
        return NUM_ZERO if not args else (args[0] if len(args) == 1 else ("or", tuple(args)))
    if kind == "not":
        a = substitute(e[1], values)
        return num(float(a[1] == 0.0)) if is_num(a) else ("not", a)
    if kind == "pw":
        pieces = tuple((substitute(v, values), substitute(c, values)) for v, c in e[1])
        other = substitute(e[2], values) if e[2] is not None else None
        return piecewise(pieces, other)
    raise ValueError(kind)


# -------------------------------------------------------- differentiation ----

def derivative(e, wrt, dvar):
    """d e / d wrt.  `dvar(name)` returns the tree of d name / d wrt for a
    variable other than `wrt` (NUM_ZERO for constants and independent ones)."""
    kind = e[0]
    if kind == "num":
        return NUM_ZERO
    if kind == "var":
        return NUM_ONE if e[1] == wrt else dvar(e[1])
    if kind == "add":
        return add(*[derivative(a, wrt, dvar) for a in e[1]])
    if kind == "neg":
        return neg(derivative(e[1], wrt, dvar))
    if kind == "mul":
        terms = []
        for i, a in enumerate(e[1]):
            da = derivative(a, wrt, dvar)
            if not is_num(da, 0.0):
                terms.append(mul(*(e[1][:i] + (da,) + e[1][i + 1:])))
        return add(*terms) if terms else NUM_ZERO
    if kind == "div":
        a, b = e[1], e[2]
        da, db = derivative(a, wrt, dvar), derivative(b, wrt, dvar)
        if is_num(db, 0.0):
            return div(da, b)
        return div(sub(mul(da, b), mul(a, db)), mul(b, b))
    if kind == "pow":
        a, b = e[1], e[2]
        da, db = derivative(a, wrt, dvar), derivative(b, wrt, dvar)
        terms = []
        if not is_num(da, 0.0):
            terms.append(mul(b, power(a, sub(b, NUM_ONE)), da))
        if not is_num(db, 0.0):
            terms.append(mul(e, call("log", a), db))
        return add(*terms) if terms else NUM_ZERO
    if kind == "call":
        f, args = e[1], e[2]
        if len(args) != 1:
            if f in ("fmin", "fmax"):
                a, b = args
                da, db = derivative(a, wrt, dvar), derivative(b, wrt, dvar)
                cond = ("cmp", "<" if f == "fmin" else ">", a, b)
                return piecewise(((da, cond),), db)
            return NUM_ZERO  # fmod: piecewise constant slope ignored
        a = args[0]
        da = derivative(a, wrt, dvar)
        if is_num(da, 0.0):
            return NUM_ZERO
        outer = {
            "exp": lambda: e,
            "log": lambda: div(NUM_ONE, a),
            "log10": lambda: div(num(1.0 / math.log(10.0)), a),
            "sqrt": lambda: div(num(0.5), e),
            "fabs": lambda: piecewise(((num(-1.0), ("cmp", "<", a, NUM_ZERO)),), NUM_ONE),
            "floor": lambda: NUM_ZERO, "ceil": lambda: NUM_ZERO,
            "sin": lambda: call("cos", a), "cos": lambda: neg(call("sin", a)),
            "tan": lambda: div(NUM_ONE, mul(call("cos", a), call("cos", a))),
            "sinh": lambda: call("cosh", a), "cosh": lambda: call("sinh", a),
            "tanh": lambda: sub(NUM_ONE, mul(e, e)),
            "asin": lambda: div(NUM_ONE, call("sqrt", sub(NUM_ONE, mul(a, a)))),
            "acos": lambda: neg(div(NUM_ONE, call("sqrt", sub(NUM_ONE, mul(a, a))))),
            "atan": lambda: div(NUM_ONE, add(NUM_ONE, mul(a, a))),
        }[f]()
        return mul(outer, da)
    if kind == "pw":
        pieces = tuple((derivative(v, wrt, dvar), c) for v, c in e[1])
        other = derivative(e[2], wrt, dvar) if e[2] is not None else None
        return piecewise(pieces, other)
    if kind in ("cmp", "and", "or", "not"):
        return NUM_ZERO
    raise ValueError(kind)
