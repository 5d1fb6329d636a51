"""Tests of the CellML code generator: reading, units, errors, expressions."""

import math
import os
import tempfile
import unittest

import expression as ex
from cellml_model import CellMLError, Model
from cpp_emitter import System
import cellml_to_cpp

HEADER = ('<?xml version="1.0"?>\n<model xmlns="http://www.cellml.org/cellml/1.0#" '
          'xmlns:cellml="http://www.cellml.org/cellml/1.0#" name="t">\n'
          '<units name="ms"><unit prefix="milli" units="second"/></units>\n'
          '<units name="per_ms"><unit prefix="milli" units="second" exponent="-1"/></units>\n'
          '<units name="mV"><unit prefix="milli" units="volt"/></units>\n'
          '<units name="V"><unit units="volt"/></units>\n')
MATH = '<math xmlns="http://www.w3.org/1998/Math/MathML">'


def write(text):
    f = tempfile.NamedTemporaryFile("w", suffix=".cellml", delete=False)
    f.write(text)
    f.close()
    return f.name


def simple_model(extra_components="", connections="", cell_math=None):
    cell_math = cell_math or ('<apply><eq/><apply><diff/><bvar><ci>time</ci></bvar><ci>y</ci></apply>'
                              '<apply><minus/><ci>k</ci></apply></apply>')
    return (HEADER +
            '<component name="c">\n'
            '<variable name="time" units="ms" public_interface="out"/>\n'
            '<variable name="y" units="mV" initial_value="1" public_interface="out"/>\n'
            '<variable name="k" units="per_ms" initial_value="2"/>\n'
            f'{MATH}{cell_math}</math>\n</component>\n' + extra_components + connections + '</model>\n')


class Reading(unittest.TestCase):
    def test_states_constants_and_time(self):
        m = Model(write(simple_model()))
        self.assertEqual(m.states, ["c/y"])
        self.assertEqual(m.constants["c/k"], 2.0)
        self.assertEqual(m.time, "c/time")

    def test_connection_with_scaled_units_is_converted(self):
        # d/dt of a variable in volts read through a connection: 1 mV = 1e-3 V.
        other = ('<component name="d"><variable name="y" units="V" public_interface="in"/>'
                 '<variable name="z" units="V"/>'
                 f'{MATH}<apply><eq/><ci>z</ci><apply><times/><cn cellml:units="dimensionless">2</cn>'
                 '<ci>y</ci></apply></apply></math></component>\n')
        conn = ('<connection><map_components component_1="c" component_2="d"/>'
                '<map_variables variable_1="y" variable_2="y"/></connection>\n')
        m = Model(write(simple_model(other, conn)))
        self.assertAlmostEqual(m.scale["d/y"], 1e-3)
        tree = ex.substitute(m.algebraic["d/z"], {"c/y": ex.num(5.0)})  # 5 mV
        self.assertAlmostEqual(tree[1], 2 * 5e-3)

    def test_dimension_mismatch_is_rejected(self):
        other = ('<component name="d"><variable name="y" units="ms" public_interface="in"/></component>\n')
        conn = ('<connection><map_components component_1="c" component_2="d"/>'
                '<map_variables variable_1="y" variable_2="y"/></connection>\n')
        with self.assertRaisesRegex(CellMLError, "another dimension"):
            Model(write(simple_model(other, conn)))


class Inputs(unittest.TestCase):
    def test_a_constant_replaced_by_an_input_is_not_folded(self):
        # dy/dt = -a, a = k, with k a constant of the file (as the slow-twitch
        # file sets its stimulus): as an input, k must stay a variable in a.
        other = ('<component name="d"><variable name="k" units="per_ms" public_interface="in"/>'
                 '<variable name="a" units="per_ms" public_interface="out"/>'
                 f'{MATH}<apply><eq/><ci>a</ci><ci>k</ci></apply></math></component>\n')
        conn = ('<connection><map_components component_1="c" component_2="d"/>'
                '<map_variables variable_1="k" variable_2="k"/></connection>\n'
                '<connection><map_components component_1="c" component_2="d"/>'
                '<map_variables variable_1="a" variable_2="a"/></connection>\n')
        text = simple_model(other, conn, '<apply><eq/><apply><diff/><bvar><ci>time</ci></bvar><ci>y</ci>'
                            '</apply><apply><minus/><ci>a</ci></apply></apply>')
        text = text.replace('<variable name="k" units="per_ms" initial_value="2"/>',
                            '<variable name="k" units="per_ms" initial_value="2" public_interface="out"/>'
                            '<variable name="a" units="per_ms" public_interface="in"/>')
        m = Model(write(text))
        s = System(m, ["c/k"], [])
        self.assertIn("c/k", ex.variables_of(s.defs["d/a"]))
        self.assertEqual(System(m, [], []).defs["d/a"], ex.num(2.0))


class Errors(unittest.TestCase):
    def assert_model_refused(self, text, message):
        with self.assertRaisesRegex(CellMLError, message):
            Model(write(text))

    def test_not_xml(self):
        self.assert_model_refused("<model><component></model>", "not well-formed XML")

    def test_unsupported_operator_names_the_element(self):
        bad = ('<apply><eq/><apply><diff/><bvar><ci>time</ci></bvar><ci>y</ci></apply>'
               '<apply><csymbol/><ci>k</ci></apply></apply>')
        self.assert_model_refused(simple_model(cell_math=bad), "component 'c'.*<csymbol>")

    def test_left_hand_side_ci_without_a_name(self):
        # Found by the libFuzzer CellML target: an element inside the <ci>
        # of a derivative left the name None (AttributeError before).
        for target in ('<ci><map_variables variable_1="a" variable_2="b"/>y</ci>', '<ci/>'):
            bad = ('<apply><eq/><apply><diff/><bvar><ci>time</ci></bvar>' + target + '</apply>'
                   '<ci>k</ci></apply>')
            self.assert_model_refused(simple_model(cell_math=bad), "component 'c'.*<ci> on the left-hand side")
        bad = '<apply><eq/><ci><sep/></ci><ci>k</ci></apply>'
        self.assert_model_refused(simple_model(cell_math=bad), "component 'c'.*<ci> on the left-hand side")

    def test_undeclared_variable(self):
        bad = ('<apply><eq/><apply><diff/><bvar><ci>time</ci></bvar><ci>y</ci></apply>'
               '<ci>nope</ci></apply>')
        self.assert_model_refused(simple_model(cell_math=bad), "undeclared variable 'nope'")

    def test_derivative_by_an_undeclared_variable(self):
        # Found by the mutation fuzzer that fuzz/cellml_fuzzer replaced: was a KeyError.
        bad = ('<apply><eq/><apply><diff/><bvar><ci>tme</ci></bvar><ci>y</ci></apply>'
               '<apply><minus/><ci>k</ci></apply></apply>')
        self.assert_model_refused(simple_model(cell_math=bad), "with respect to undeclared variable 'tme'")

    def test_nul_in_a_file_name(self):
        # Found by the mutation fuzzer that fuzz/cellml_fuzzer replaced: was a ValueError.
        with self.assertRaisesRegex(CellMLError, "not a usable file name"):
            Model("hod\x00gkin.cellml")

    def test_undefined_units(self):
        text = simple_model().replace('units="per_ms" initial_value', 'units="furlongs" initial_value')
        self.assert_model_refused(text, "units 'furlongs' are not defined")

    def test_algebraic_loop(self):
        other = ('<component name="d"><variable name="a" units="V"/><variable name="b" units="V"/>'
                 f'{MATH}<apply><eq/><ci>a</ci><ci>b</ci></apply><apply><eq/><ci>b</ci><ci>a</ci></apply>'
                 '</math></component>\n')
        m = Model(write(simple_model(other)))
        with self.assertRaisesRegex(CellMLError, "algebraic loop"):
            System(m, [], [])

    def assert_role_map_refused(self, content, message):
        f = tempfile.NamedTemporaryFile("wb", suffix=".roles", delete=False)
        f.write(content)
        f.close()
        with self.assertRaisesRegex(CellMLError, message):
            cellml_to_cpp.RoleMap(f.name)

    def test_role_map_unknown_key_names_the_line(self):
        self.assert_role_map_refused(b"model = x.cellml\nname = t\nmembrane potentail = c/y\n",
                                     r"\.roles:3: unknown key 'membrane potentail'")

    def test_unit_exponent_not_a_number(self):
        # Found by fuzz/cellml_fuzzer: was a ValueError from float().
        text = simple_model().replace('units="second" exponent="-1"', 'units="second" exponent="-:"')
        self.assert_model_refused(text, "the exponent '-:' of a unit in units 'per_ms' is not a number")

    def test_units_factor_out_of_range(self):
        text = simple_model().replace('units="second" exponent="-1"', 'units="second" exponent="-1e9"')
        self.assert_model_refused(text, "the factor of units 'per_ms' is not a finite")

    def test_rational_number_with_zero_denominator(self):
        bad = ('<apply><eq/><apply><diff/><bvar><ci>time</ci></bvar><ci>y</ci></apply>'
               '<cn type="rational" cellml:units="per_ms">1<sep/>0</cn></apply>')
        self.assert_model_refused(simple_model(cell_math=bad), "cannot read number <cn type='rational'>")

    def test_role_map_not_utf8_names_the_line(self):
        # Found by fuzz/cellml_fuzzer: was a UnicodeDecodeError.
        self.assert_role_map_refused(b"model = x.cellml\nname = t\ndescription = caf\xe9\n",
                                     r"\.roles:3: not UTF-8 text \(byte 0xe9\)")


class Expressions(unittest.TestCase):
    def test_constants_that_python_cannot_fold_are_left_to_the_compiled_code(self):
        # Python raises (or turns complex) where C gives inf or NaN: such
        # constants stay expressions instead of stopping the generator.
        self.assertEqual(ex.power(ex.num(-8.0), ex.num(1 / 3))[0], "pow")
        self.assertEqual(ex.power(ex.num(0.0), ex.num(-1.0))[0], "pow")
        self.assertEqual(ex.power(ex.num(10.0), ex.num(400.0))[0], "pow")
        self.assertEqual(ex.call("exp", ex.num(1e4))[0], "call")
        self.assertEqual(ex.call("log", ex.num(-1.0))[0], "call")
        self.assertEqual(ex.power(ex.num(2.0), ex.num(3.0)), ex.num(8.0))
        self.assertEqual(ex.call("exp", ex.num(0.0)), ex.num(1.0))

    def test_folding(self):
        x = ("var", "x")
        self.assertEqual(ex.mul(ex.num(1.0), x), x)
        self.assertEqual(ex.add(x, ex.num(0.0)), x)
        self.assertEqual(ex.mul(ex.num(2.0), ex.num(3.0)), ex.num(6.0))

    def test_derivative_by_finite_differences(self):
        x, y = ("var", "x"), ("var", "y")
        e = ex.div(ex.mul(ex.call("exp", ex.mul(ex.num(0.3), x)), y),
                   ex.add(ex.num(1.0), ex.power(x, ex.num(2.0))))
        d = ex.derivative(e, "x", lambda v: ex.NUM_ZERO)

        def value(tree, xv):
            return ex.substitute(tree, {"x": ex.num(xv), "y": ex.num(1.7)})[1]

        h = 1e-6
        fd = (value(e, 0.8 + h) - value(e, 0.8 - h)) / (2 * h)
        self.assertAlmostEqual(value(d, 0.8), fd, places=7)

    def test_piecewise_with_equal_values_folds(self):
        x = ("var", "x")
        cond = ("cmp", "<", x, ex.NUM_ZERO)
        self.assertEqual(ex.piecewise(((ex.NUM_ZERO, cond),), ex.NUM_ZERO), ex.NUM_ZERO)

    def test_piecewise_folds_known_conditions(self):
        p = ex.piecewise(((ex.num(1.0), ex.num(0.0)), (ex.num(2.0), ex.num(1.0))), ex.num(3.0))
        self.assertEqual(p, ex.num(2.0))


class ShippedModels(unittest.TestCase):
    def hodgkin_huxley_roles(self, extra):
        models = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "models"))
        text = open(os.path.join(models, "hodgkin_huxley_1952.roles")).read()
        text = text.replace("model = hodgkin_huxley_1952.cellml",
                            "model = " + os.path.join(models, "hodgkin_huxley_1952.cellml"))
        path = write(text + "\n" + extra)
        for leftover in (path, path + ".cc"):
            self.addCleanup(lambda f=leftover: os.path.exists(f) and os.remove(f))
        return path

    def test_adaptive_implicit_block(self):
        # The adaptive block is the implicit states followed by the added
        # ones, with its own kernel; without the key, the ordinary block.
        roles = self.hodgkin_huxley_roles("implicit = membrane/V, sodium_channel_m_gate/m\n"
                                          "adaptive implicit = sodium_channel_h_gate/h\n")
        out = roles + ".cc"
        cellml_to_cpp.generate(roles, out)
        code = open(out).read()
        self.assertIn("void rhs_and_adaptive_jacobian(", code)
        self.assertIn("adaptive_implicit_states[] = {\n  0,\n  1,\n  2}", code)
        self.assertIn("3, adaptive_implicit_states, adaptive_implicit_pattern, &rhs_and_adaptive_jacobian", code)
        self.assertIn("&factorize_adaptive_implicit, &solve_adaptive_implicit}", code)
        plain = self.hodgkin_huxley_roles("implicit = membrane/V\n")
        cellml_to_cpp.generate(plain, plain + ".cc")
        code = open(plain + ".cc").read()
        self.assertNotIn("rhs_and_adaptive_jacobian", code)
        # Without an adaptive block its elimination is the ordinary one's.
        self.assertIn("1, implicit_states, implicit_pattern, &rhs_and_jacobian,\n"
                      "  &factorize_implicit, &solve_implicit,\n  &factorize_implicit, &solve_implicit}", code)

    def test_adaptive_implicit_state_already_implicit(self):
        roles = self.hodgkin_huxley_roles("implicit = membrane/V\nadaptive implicit = membrane/V\n")
        with self.assertRaisesRegex(CellMLError, r":18: adaptive implicit state 'membrane/V' is in the implicit block already"):
            cellml_to_cpp.generate(roles, roles + ".cc")

    def test_shipped_models_read(self):
        models = os.path.join(os.path.dirname(__file__), "..", "..", "models")
        counts = {"shorten_ocallaghan_davidson_soboleva_2007.cellml": 56,
                  "new_slow_TK_2014_12_08.cellml": 57, "hodgkin_huxley_1952.cellml": 4}
        for name, n in counts.items():
            self.assertEqual(len(Model(os.path.join(models, name)).states), n, name)


if __name__ == "__main__":
    unittest.main()


class BlockElimination(unittest.TestCase):
    """The generated LU of an implicit block, run here in Python on numbers
    (the C++ is the same statements, one per line)."""

    @staticmethod
    def run_generated(code, name, W_entries, gamma_dt, v):
        """Executes the straight-line body of factorize_/solve_ for one cell."""
        import re
        factor_body = code[code.index(f"void factorize_{name}"):code.index(f"void solve_{name}")]
        solve_body = code[code.index(f"void solve_{name}"):]
        W = dict(W_entries)
        env = {"g": gamma_dt}

        def run(body, env, arrays):
            for line in body.splitlines():
                line = line.strip()
                if not line.endswith(";") or line.startswith(("for", "#", "void")):
                    continue
                line = line.rstrip(";").replace("const double ", "").replace("double ", "")
                line = re.sub(r"(\w+)\[(\d+) \* ld \+ c\]", lambda m: f"{m.group(1)}[{m.group(2)}]", line)
                line = line.replace("[c]", "[0]")
                target, op, expr = re.match(r"(\S+) (=|\*=|-=|\+=) (.*)", line).groups()
                value = eval(expr, {}, {**env, **arrays})
                holder, key = (arrays[target[0]], int(target[2:-1])) if "[" in target else (env, target)
                old = holder[key] if key in holder else 0.0
                holder[key] = {"=": value, "*=": old * value, "-=": old - value, "+=": old + value}[op]

        arrays = {"W": W, "v": dict(enumerate(v)), "gamma_dt": [gamma_dt]}
        run(factor_body, env, arrays)
        run(solve_body, {}, arrays)
        return [arrays["v"][k] for k in range(len(v))]

    def test_arrowhead_is_eliminated_without_fill_and_solves(self):
        from block_elimination import block_elimination, elimination_order
        m = 5
        pattern = [1 if (i == j or i == 0 or j == 0) else 0 for i in range(m) for j in range(m)]
        nz = [bool(p) for p in pattern]
        order = elimination_order(nz, m)
        self.assertNotEqual(order[0], 0)  # the hub is not the first pivot
        code, n_ops = block_elimination("t", list(range(m)), pattern)
        # No fill: a multiplier and one update per leaf, no entry started at zero.
        self.assertEqual(n_ops, 2 * (m - 1))
        self.assertNotIn("= 0.0;", code)
        # J with a dominant diagonal; W = I - g J; solve W x = v and compare.
        J = {(i, j): (-3.0 - i if i == j else 0.3 + 0.1 * i - 0.05 * j) for i in range(m) for j in range(m)
             if pattern[i * m + j]}
        g = 0.7
        entries = {i * m + j: J[(i, j)] for (i, j) in J}
        v = [1.0, -2.0, 0.5, 3.0, -1.0]
        x = self.run_generated(code, "t", entries, g, v)
        for i in range(m):
            Wx = sum(((1.0 if i == j else 0.0) - g * J.get((i, j), 0.0)) * x[j] for j in range(m))
            self.assertAlmostEqual(Wx, v[i], places=12)
