"""Reading CellML 1.0/1.1 files into a flat system of equations.

The reader resolves components, variables, connections and units into one
namespace of *canonical* variables: every set of connected variables becomes
one canonical variable (the one that is defined by an equation, an initial
value or a time derivative).  A reference to a connected variable whose units
differ by a factor from the canonical one is scaled; a dimension mismatch is
an error.  Only the standard library is used so that the build needs nothing
beyond Python 3.
"""

import math
import xml.etree.ElementTree as ET

CELLML_NS = ("http://www.cellml.org/cellml/1.0#", "http://www.cellml.org/cellml/1.1#")
MATHML_NS = "http://www.w3.org/1998/Math/MathML"


class CellMLError(Exception):
    """An error in a CellML file, with the element and the problem named."""


def _local(tag):
    return tag.split("}", 1)[1] if "}" in tag else tag


def _ns(tag):
    return tag[1:].split("}", 1)[0] if tag.startswith("{") else ""


# ---------------------------------------------------------------- units ----

_BASE = ("ampere", "candela", "kelvin", "kilogram", "metre", "mole", "second")
_PREFIX = {
    "yotta": 24, "zetta": 21, "exa": 18, "peta": 15, "tera": 12, "giga": 9,
    "mega": 6, "kilo": 3, "hecto": 2, "deka": 1, "deca": 1, "deci": -1,
    "centi": -2, "milli": -3, "micro": -6, "nano": -9, "pico": -12,
    "femto": -15, "atto": -18, "zepto": -21, "yocto": -24,
}


def _dim(factor=1.0, **exps):
    d = {b: 0.0 for b in _BASE}
    d.update(exps)
    return (factor, d)


# The standard units of CellML 1.0 (section 5.2.1), as factor and exponents.
_STANDARD_UNITS = {
    "dimensionless": _dim(),
    "ampere": _dim(ampere=1), "candela": _dim(candela=1), "kelvin": _dim(kelvin=1),
    "kilogram": _dim(kilogram=1), "metre": _dim(metre=1), "meter": _dim(metre=1),
    "mole": _dim(mole=1), "second": _dim(second=1),
    "becquerel": _dim(second=-1), "celsius": _dim(kelvin=1),
    "coulomb": _dim(ampere=1, second=1),
    "farad": _dim(ampere=2, second=4, kilogram=-1, metre=-2),
    "gram": _dim(1e-3, kilogram=1), "gray": _dim(metre=2, second=-2),
    "henry": _dim(kilogram=1, metre=2, second=-2, ampere=-2),
    "hertz": _dim(second=-1), "joule": _dim(kilogram=1, metre=2, second=-2),
    "katal": _dim(mole=1, second=-1), "liter": _dim(1e-3, metre=3),
    "litre": _dim(1e-3, metre=3), "lumen": _dim(candela=1), "lux": _dim(candela=1, metre=-2),
    "newton": _dim(kilogram=1, metre=1, second=-2),
    "ohm": _dim(kilogram=1, metre=2, second=-3, ampere=-2),
    "pascal": _dim(kilogram=1, metre=-1, second=-2), "radian": _dim(),
    "siemens": _dim(kilogram=-1, metre=-2, second=3, ampere=2), "sievert": _dim(metre=2, second=-2),
    "steradian": _dim(), "tesla": _dim(kilogram=1, second=-2, ampere=-1),
    "volt": _dim(kilogram=1, metre=2, second=-3, ampere=-1),
    "watt": _dim(kilogram=1, metre=2, second=-3),
    "weber": _dim(kilogram=1, metre=2, second=-2, ampere=-1),
}


class UnitSystem:
    """Resolves named units (model and component scope) to factor and dimension."""

    def __init__(self, filename):
        self.filename = filename
        self.definitions = {}  # (scope, name) -> element
        self.cache = {}

    def add(self, scope, element):
        name = element.get("name")
        if name is None:
            raise CellMLError(f"{self.filename}: <units> element without a name")
        self.definitions[(scope, name)] = element

    def resolve(self, name, scope=None, _stack=()):
        key = (scope, name)
        if key in self.cache:
            return self.cache[key]
        if (scope, name) in self.definitions:
            element = self.definitions[(scope, name)]
        elif (None, name) in self.definitions:
            return self.resolve(name, None, _stack)
        elif name in _STANDARD_UNITS:
            return _STANDARD_UNITS[name]
        else:
            raise CellMLError(f"{self.filename}: units '{name}' are not defined")
        if key in _stack:
            raise CellMLError(f"{self.filename}: units '{name}' are defined in terms of themselves")
        if element.get("base_units") == "yes":
            result = _dim(**{name: 1})
            self.cache[key] = result
            return result
        factor = 1.0
        dims = {b: 0.0 for b in _BASE}
        for unit in element:
            if _local(unit.tag) != "unit":
                continue
            uname = unit.get("units")
            if uname is None:
                raise CellMLError(f"{self.filename}: <unit> in units '{name}' has no 'units' attribute")
            ufactor, udims = self.resolve(uname, scope, _stack + (key,))
            prefix = unit.get("prefix", "0")
            if prefix in _PREFIX:
                p = _PREFIX[prefix]
            else:
                try:
                    p = int(prefix)
                except ValueError:
                    raise CellMLError(f"{self.filename}: unknown prefix '{prefix}' in units '{name}'")
            exponent = self._attribute_number(unit, "exponent", "1", name)
            multiplier = self._attribute_number(unit, "multiplier", "1", name)
            if self._attribute_number(unit, "offset", "0", name) != 0.0:
                raise CellMLError(f"{self.filename}: units '{name}' have an offset, which is not supported")
            try:
                factor *= multiplier * (ufactor * 10.0 ** p) ** exponent
            except (OverflowError, ZeroDivisionError):
                factor = math.inf
            if not (isinstance(factor, float) and math.isfinite(factor) and factor != 0.0):
                raise CellMLError(f"{self.filename}: the factor of units '{name}' is not a finite, "
                                  "nonzero real number")
            for b in _BASE:
                dims[b] = dims.get(b, 0.0) + exponent * udims.get(b, 0.0)
            for b, e in udims.items():
                if b not in _BASE:
                    dims[b] = dims.get(b, 0.0) + exponent * e
        result = (factor, dims)
        self.cache[key] = result
        return result

    def _attribute_number(self, unit, attribute, default, name):
        text = unit.get(attribute, default)
        try:
            return float(text)
        except ValueError:
            raise CellMLError(f"{self.filename}: the {attribute} '{text}' of a unit in units '{name}' "
                              "is not a number")


def _same_dimension(a, b):
    keys = set(a[1]) | set(b[1])
    return all(abs(a[1].get(k, 0.0) - b[1].get(k, 0.0)) < 1e-12 for k in keys)


# ----------------------------------------------------------- variables ----

class Variable:
    def __init__(self, component, name, units, initial_value, public, private):
        self.component = component
        self.name = name
        self.units = units
        self.initial_value = initial_value
        self.public = public
        self.private = private

    @property
    def qualified(self):
        return f"{self.component}/{self.name}"


class Model:
    """The flat equation system of one CellML model.

    After construction:
      canonical[q]      canonical qualified name for every qualified name q
      scale[q]          factor: value of q = value of canonical[q] * scale[q]
      states            ordered list of canonical state names
      rhs[s]            expression tree of d s / d time
      algebraic[v]      expression tree for every algebraic variable
      constants[v]      numeric value of every constant
      initial[s]        initial value of every state
      time              canonical name of the variable of integration
    """

    def __init__(self, filename, extensions=(), connections=(), replacements=None, defaults=None):
        """Reads `filename`. Optionally merges the components of the CellML
        files `extensions` (the same namespace; their `in` variables are tied
        to the model by `connections`, pairs of qualified names), replaces in
        the equations of the original components every reference to a
        variable by another (`replacements`, qualified name -> qualified
        name) and sets constants to other values (`defaults`)."""
        self.filename = filename
        roots = [self._parse(filename)] + [self._parse(f) for f in extensions]
        root = roots[0]
        self.name = root.get("name", "model")
        self.units = UnitSystem(filename)
        self.variables = {}
        self._equations = []  # (component, lhs_kind, lhs_qualified, expr_element, eq_element_id)
        self._extension_components = set()
        for index, r in enumerate(roots):
            for element in r:
                kind = _local(element.tag)
                if kind == "units":
                    name = element.get("name")
                    if index > 0 and (None, name) in self.units.definitions:
                        before = self.units.resolve(name)
                        self.units.cache.clear()
                        self.units.add(None, element)
                        after = self.units.resolve(name)
                        if not _same_dimension(before, after) or abs(before[0] - after[0]) > 1e-12 * abs(after[0]):
                            raise CellMLError(f"{extensions[index - 1]}: units '{name}' differ from the "
                                              f"model's units of that name")
                    else:
                        self.units.add(None, element)
                elif kind == "import":
                    raise CellMLError(f"{filename}: <import> is not supported; flatten the model first")
        for index, r in enumerate(roots):
            for element in r:
                if _local(element.tag) == "component":
                    if index > 0:
                        name = element.get("name")
                        if any(q.startswith(name + "/") for q in self.variables):
                            raise CellMLError(f"{extensions[index - 1]}: component '{name}' exists in the "
                                              "model already")
                        self._extension_components.add(name)
                    self._read_component(element)
        self._read_connections(roots, connections)
        self._replacements = dict(replacements or {})
        self._classify()
        for q, value in (defaults or {}).items():
            if q not in self.variables or self.canonical[q] not in self.constants:
                raise CellMLError(f"{filename}: a default is given for '{q}', which is not a constant")
            self.constants[self.canonical[q]] = float(value)

    @staticmethod
    def _parse(filename):
        try:
            tree = ET.parse(filename)
        except ET.ParseError as e:
            raise CellMLError(f"{filename}: not well-formed XML: {e}")
        except OSError as e:
            raise CellMLError(f"{filename}: cannot be read: {e.strerror}")
        except ValueError as e:  # e.g. a NUL character in the file name
            raise CellMLError(f"{filename!r}: not a usable file name: {e}")
        root = tree.getroot()
        if _local(root.tag) != "model" or _ns(root.tag) not in CELLML_NS:
            raise CellMLError(
                f"{filename}: root element is <{_local(root.tag)}> in namespace '{_ns(root.tag)}', "
                "expected a CellML 1.0 or 1.1 <model>")
        return root

    # -- reading --------------------------------------------------------
    def _read_component(self, element):
        cname = element.get("name")
        if not cname:
            raise CellMLError(f"{self.filename}: <component> without a name")
        for child in element:
            if _local(child.tag) == "units":
                self.units.add(cname, child)
        for child in element:
            kind = _local(child.tag)
            if kind == "variable":
                name = child.get("name")
                units = child.get("units")
                if not name or not units:
                    raise CellMLError(
                        f"{self.filename}: <variable> in component '{cname}' needs 'name' and 'units'")
                init = child.get("initial_value")
                v = Variable(cname, name, units, init, child.get("public_interface", "none"),
                             child.get("private_interface", "none"))
                if v.qualified in self.variables:
                    raise CellMLError(f"{self.filename}: variable '{name}' declared twice in component '{cname}'")
                self.units.resolve(units, cname)  # fails early for undefined units
                self.variables[v.qualified] = v
            elif kind == "math":
                if _ns(child.tag) != MATHML_NS:
                    raise CellMLError(f"{self.filename}: <math> in component '{cname}' is not MathML")
                for eq in child:
                    self._read_equation(cname, eq)

    def _read_equation(self, cname, apply):
        if _local(apply.tag) != "apply":
            raise CellMLError(
                f"{self.filename}: component '{cname}': expected <apply><eq/>...</apply> in <math>, "
                f"found <{_local(apply.tag)}>")
        kids = list(apply)
        if not kids or _local(kids[0].tag) != "eq" or len(kids) != 3:
            eqid = apply.get("id", "")
            raise CellMLError(
                f"{self.filename}: component '{cname}': equation {eqid} is not of the form lhs = rhs")
        lhs, rhs = kids[1], kids[2]
        if _local(lhs.tag) == "ci":
            self._equations.append((cname, "algebraic", self._ci_name(cname, lhs), rhs, apply.get("id")))
        elif _local(lhs.tag) == "apply" and lhs and _local(lhs[0].tag) == "diff":
            parts = list(lhs)
            bvar = [p for p in parts if _local(p.tag) == "bvar"]
            target = [p for p in parts if _local(p.tag) == "ci"]
            if len(bvar) != 1 or len(target) != 1:
                raise CellMLError(f"{self.filename}: component '{cname}': malformed <diff>")
            bv = [p for p in bvar[0] if _local(p.tag) == "ci"]
            if len(bv) != 1 or any(_local(p.tag) == "degree" for p in bvar[0]):
                raise CellMLError(f"{self.filename}: component '{cname}': only first derivatives are supported")
            self._equations.append((cname, "state", self._ci_name(cname, target[0]), rhs,
                                    self._ci_name(cname, bv[0])))
        else:
            raise CellMLError(
                f"{self.filename}: component '{cname}': the left-hand side of an equation must be "
                "a variable or a time derivative")

    def _ci_name(self, cname, element):
        """The variable name of a <ci> on an equation's left-hand side: its
        text, which must be there and hold the whole content."""
        name = (element.text or "").strip()
        if not name or len(element):
            raise CellMLError(f"{self.filename}: component '{cname}': a <ci> on the left-hand side of an "
                              "equation must hold a variable name and nothing else")
        return name

    def _read_connections(self, roots, extra):
        parent = {q: q for q in self.variables}

        def find(q):
            while parent[q] != q:
                parent[q] = parent[parent[q]]
                q = parent[q]
            return q

        for q1, q2 in extra:
            for q in (q1, q2):
                if q not in self.variables:
                    raise CellMLError(f"{self.filename}: connection {q1} = {q2} names unknown variable '{q}'")
            parent[find(q1)] = find(q2)
        for connection in (c for r in roots for c in r):
            if _local(connection.tag) != "connection":
                continue
            comps = [c for c in connection if _local(c.tag) == "map_components"]
            if len(comps) != 1:
                raise CellMLError(f"{self.filename}: <connection> needs exactly one <map_components>")
            c1, c2 = comps[0].get("component_1"), comps[0].get("component_2")
            for mv in connection:
                if _local(mv.tag) != "map_variables":
                    continue
                q1 = f"{c1}/{mv.get('variable_1')}"
                q2 = f"{c2}/{mv.get('variable_2')}"
                for q in (q1, q2):
                    if q not in self.variables:
                        raise CellMLError(
                            f"{self.filename}: <map_variables> between '{c1}' and '{c2}' names "
                            f"unknown variable '{q}'")
                parent[find(q1)] = find(q2)
        self._groups = {}
        for q in self.variables:
            self._groups.setdefault(find(q), []).append(q)

    # -- classification ----------------------------------------------------
    def _classify(self):
        defined = {}
        for (cname, kind, target, rhs, extra) in self._equations:
            q = f"{cname}/{target}"
            if q not in self.variables:
                raise CellMLError(
                    f"{self.filename}: component '{cname}': equation for undeclared variable '{target}'")
            defined.setdefault(q, []).append((kind, rhs, cname, extra))
        self.canonical = {}
        for root, members in self._groups.items():
            sources = [q for q in members
                       if q in defined or self.variables[q].initial_value is not None]
            if len(sources) > 1:
                raise CellMLError(
                    f"{self.filename}: connected variables {', '.join(sources)} are each given a value")
            source = sources[0] if sources else sorted(members)[0]
            for q in members:
                self.canonical[q] = source
        # units along connections: scale or reject
        self.scale = {}
        for q, src in self.canonical.items():
            a = self.units.resolve(self.variables[q].units, self.variables[q].component)
            b = self.units.resolve(self.variables[src].units, self.variables[src].component)
            if not _same_dimension(a, b):
                raise CellMLError(
                    f"{self.filename}: variable '{q}' [{self.variables[q].units}] is connected to "
                    f"'{src}' [{self.variables[src].units}], whose units have another dimension")
            # value_q * factor_q = value_src * factor_src
            ratio = b[0] / a[0]
            self.scale[q] = 1.0 if abs(ratio - 1.0) < 1e-12 else ratio
        self.time = None
        self.states, self.rhs, self.algebraic = [], {}, {}
        self.constants, self.initial = {}, {}
        for q, eqs in defined.items():
            if len(eqs) > 1:
                raise CellMLError(f"{self.filename}: variable '{q}' is defined by more than one equation")
        from expression import parse_mathml, substitute  # local import keeps modules separate
        for a, b in self._replacements.items():
            for q in (a, b):
                if q not in self.variables:
                    raise CellMLError(f"{self.filename}: replacement {a} -> {b} names unknown variable '{q}'")
        for (cname, kind, target, rhs, extra) in self._equations:
            q = f"{cname}/{target}"
            expr = parse_mathml(rhs, cname, self)
            if self._replacements and cname not in self._extension_components:
                expr = substitute(expr, {self.canonical[a]: ("var", self.canonical[b])
                                         for a, b in self._replacements.items()})
            if kind == "state":
                if f"{cname}/{extra}" not in self.canonical:
                    raise CellMLError(f"{self.filename}: component '{cname}': the derivative of '{target}' "
                                      f"is taken with respect to undeclared variable '{extra}'")
                tq = self.canonical[f"{cname}/{extra}"]
                if self.time is None:
                    self.time = tq
                elif self.time != tq:
                    raise CellMLError(f"{self.filename}: more than one variable of integration "
                                      f"('{self.time}' and '{tq}')")
                init = self.variables[q].initial_value
                if init is None:
                    raise CellMLError(f"{self.filename}: state '{q}' has no initial_value")
                self.initial[q] = self._initial_number(q, init)
                self.states.append(q)
                self.rhs[q] = expr
            else:
                if self.variables[q].initial_value is not None:
                    raise CellMLError(f"{self.filename}: variable '{q}' has both an initial_value and an equation")
                self.algebraic[q] = expr
        for q, v in self.variables.items():
            if self.canonical[q] == q and v.initial_value is not None and q not in self.initial:
                self.constants[q] = self._initial_number(q, v.initial_value)
        if self.time is None:
            raise CellMLError(f"{self.filename}: the model has no time derivatives")
        for q in self.variables:
            c = self.canonical[q]
            if (c not in self.constants and c not in self.algebraic and c not in self.rhs
                    and c != self.time):
                raise CellMLError(f"{self.filename}: variable '{q}' is never given a value")

    def _initial_number(self, q, text):
        try:
            return float(text)
        except ValueError:
            ref = f"{self.variables[q].component}/{text}"
            if ref in self.variables and self.variables[self.canonical[ref]].initial_value is not None:
                return self._initial_number(self.canonical[ref],
                                            self.variables[self.canonical[ref]].initial_value)
            raise CellMLError(f"{self.filename}: initial_value '{text}' of '{q}' is neither a number "
                              "nor a constant of the same component")

    def lookup(self, cname, name):
        """Canonical name and scale of variable `name` referenced in component `cname`."""
        q = f"{cname}/{name}"
        if q not in self.variables:
            raise CellMLError(f"{self.filename}: component '{cname}' refers to undeclared variable '{name}'")
        return self.canonical[q], self.scale[q]

    def resolve_role(self, qualified, role):
        if qualified not in self.variables:
            raise CellMLError(f"{self.filename}: role '{role}' names '{qualified}', which is not a variable "
                              "of the model (write component/variable)")
        return self.canonical[qualified]

    def units_of(self, canonical):
        return self.variables[canonical].units
