#!/usr/bin/env python3
"""myocem's CellML code generator.

    cellml_to_cpp.py ROLE_MAP OUTPUT.cc

reads a role map (see doc/cell_models.md), the CellML file it names, and
writes one C++ source file with the model's vectorizable kernels and its
self-registration with myocem's cell-model registry.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from block_elimination import block_elimination  # noqa: E402
import expression as ex  # noqa: E402
from cellml_model import CellMLError, Model  # noqa: E402
from cpp_emitter import KernelWriter, System, cpp_number, identifier  # noqa: E402

ROLE_KEYS = {
    "model": "the CellML file, relative to the role map",
    "name": "the name under which the model is registered (set Cell model = NAME)",
    "description": "one line for the documentation",
    "membrane potential": "state: the transmembrane potential in mV",
    "membrane capacitance": "constant: Cm in uF/cm^2 (the ionic current is Cm * dVm/dt without stimulus)",
    "stimulus current": "variable replaced by the simulator's stimulus input (uA/cm^2, depolarizing > 0)",
    "input": "LABEL = VARIABLE: any other variable replaced by a per-cell input",
    "state": "LABEL = VARIABLE: a state with a role (A1, A2, D2, Ca1, ...)",
    "output": "LABEL = VARIABLE: an algebraic variable that the kernels can evaluate",
    "parameter": "VARIABLE: a constant that a .prm file may override",
    "extension": "a CellML file whose components are added to the model (relative to the role map)",
    "connect": "VARIABLE = VARIABLE: ties an `in` variable of an extension to a variable of the model",
    "replace": "VARIABLE = VARIABLE: in the model's own equations, the first is replaced by the second",
    "default": "VARIABLE = NUMBER: another value of a constant",
    "implicit": "VARIABLE, ...: states whose coupled block of the Jacobian the semi-implicit scheme "
                "treats implicitly (the rest: its diagonal)",
    "adaptive implicit": "VARIABLE, ...: states added to that block for adaptive 0D steps, whose long "
                         "steps need more of the stiff couplings implicit (e.g. the cross-bridge cycle)",
}


class RoleMap:
    def __init__(self, path):
        self.path = path
        self.single = {}
        self.labelled = {"input": [], "state": [], "output": [], "connect": [], "replace": [],
                         "default": []}
        self.extensions = []
        self.parameters = []
        self.implicit = []
        self.adaptive_implicit = []
        try:
            with open(path, "rb") as f:
                raw_bytes = f.read()
        except OSError as e:
            raise CellMLError(f"{path}: cannot be read: {e.strerror}")
        try:
            text = raw_bytes.decode("utf-8").splitlines()
        except UnicodeDecodeError as e:
            line = raw_bytes.count(b"\n", 0, e.start) + 1
            raise CellMLError(f"{path}:{line}: not UTF-8 text (byte 0x{raw_bytes[e.start]:02x})")
        for lineno, raw in enumerate(text, 1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            if "=" not in line and not line.startswith("parameter"):
                raise CellMLError(f"{path}:{lineno}: expected 'key = value', found '{raw.strip()}'")
            key, _, value = line.partition("=")
            key, value = key.strip(), value.strip()
            words = key.split(None, 1)
            if words and words[0] in self.labelled:
                if len(words) != 2:
                    raise CellMLError(f"{path}:{lineno}: '{words[0]}' needs a label: "
                                      f"'{words[0]} LABEL = component/variable'")
                self.labelled[words[0]].append((words[1], value, lineno))
            elif key == "extension":
                self.extensions.append((value, lineno))
            elif key in ("parameter", "implicit", "adaptive implicit"):
                target = {"parameter": self.parameters, "implicit": self.implicit,
                          "adaptive implicit": self.adaptive_implicit}[key]
                for v in value.split(","):
                    if v.strip():
                        target.append((v.strip(), lineno))
            elif key in ROLE_KEYS:
                if key in self.single:
                    raise CellMLError(f"{path}:{lineno}: '{key}' is given twice")
                self.single[key] = (value, lineno)
            else:
                raise CellMLError(f"{path}:{lineno}: unknown key '{key}'; known keys: "
                                  + ", ".join(sorted(ROLE_KEYS)))
        for key in ("model", "name", "membrane potential", "stimulus current", "membrane capacitance"):
            if key not in self.single:
                raise CellMLError(f"{path}: the required key '{key}' is missing")

    def get(self, key):
        return self.single[key][0]


def c_string(s):
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def c_array(ctype, name, values, fmt):
    if not values:
        return f"constexpr {ctype} *{name} = nullptr;"
    body = ",\n  ".join(fmt(v) for v in values)
    return f"constexpr {ctype} {name}[] = {{\n  {body}}};"


def generate(role_path, output_path):
    roles = RoleMap(role_path)
    model_path = os.path.join(os.path.dirname(os.path.abspath(role_path)), roles.get("model"))
    here = os.path.dirname(os.path.abspath(role_path))
    defaults = {}
    for q, value, lineno in roles.labelled["default"]:
        try:
            defaults[q] = float(value)
        except ValueError:
            raise CellMLError(f"{role_path}:{lineno}: the default of '{q}' is not a number: '{value}'")
    model = Model(model_path, extensions=[os.path.join(here, f) for f, _ in roles.extensions],
                  connections=[(a, b) for a, b, _ in roles.labelled["connect"]],
                  replacements={a: b for a, b, _ in roles.labelled["replace"]}, defaults=defaults)

    def role(qualified, what, lineno):
        try:
            return model.resolve_role(qualified, what)
        except CellMLError as e:
            raise CellMLError(f"{role_path}:{lineno}: {e}")

    vm = role(roles.get("membrane potential"), "membrane potential", roles.single["membrane potential"][1])
    if vm not in model.states:
        raise CellMLError(f"{role_path}: the membrane potential '{vm}' is not a state of the model")
    cm = role(roles.get("membrane capacitance"), "membrane capacitance", roles.single["membrane capacitance"][1])
    stim = role(roles.get("stimulus current"), "stimulus current", roles.single["stimulus current"][1])

    input_labels = ["stimulus current"] + [l for l, _, _ in roles.labelled["input"]]
    inputs = [stim] + [role(v, l, n) for l, v, n in roles.labelled["input"]]
    def resolve_list(entries, allowed, what):
        """Canonical names of a role-map list, each once, each in `allowed`."""
        names = []
        for v, lineno in entries:
            c = role(v, what, lineno)
            if c not in allowed:
                raise CellMLError(f"{role_path}:{lineno}: {what} '{v}' is not a "
                                  f"{'constant' if allowed is model.constants else 'state'} of the model")
            if c not in names:
                names.append(c)
        return names

    parameters = resolve_list(roles.parameters, model.constants, "parameter")
    if cm not in parameters:
        parameters.append(cm)  # needed at run time for the monodomain
    system = System(model, inputs, parameters)

    state_roles = []
    for label, v, lineno in roles.labelled["state"]:
        c = role(v, label, lineno)
        if c not in model.states:
            raise CellMLError(f"{role_path}:{lineno}: state role '{label}' names '{v}', which is not a state")
        state_roles.append((label, model.states.index(c)))
    state_roles.insert(0, ("Vm", model.states.index(vm)))

    outputs = []
    for label, v, lineno in roles.labelled["output"]:
        c = role(v, label, lineno)
        if c not in system.defs and c not in model.states:
            raise CellMLError(f"{role_path}:{lineno}: output '{label}' names '{v}', which is not computed "
                              "by an equation of the model")
        outputs.append((label, c))

    ld = "ld"
    rhs_targets = [(f"dydt[{k} * {ld} + c]", system.rhs[s]) for k, s in enumerate(model.states)]
    writer = KernelWriter(system)
    sig = ("void rhs(const std::size_t n_cells, const double t, const double *MYOCEM_RESTRICT y, "
           "const std::size_t ld, const double *MYOCEM_RESTRICT parameters, "
           "const double *MYOCEM_RESTRICT inputs, double *MYOCEM_RESTRICT dydt)")
    rhs_code = writer.write(sig, rhs_targets)

    jac, extra = system.diagonal_jacobian()
    jwriter = KernelWriter(system, extra)
    jac_targets = rhs_targets + [(f"jac_diag[{k} * {ld} + c]", jac[s]) for k, s in enumerate(model.states)]
    sig = ("void rhs_and_diagonal(const std::size_t n_cells, const double t, const double *MYOCEM_RESTRICT y, "
           "const std::size_t ld, const double *MYOCEM_RESTRICT parameters, "
           "const double *MYOCEM_RESTRICT inputs, double *MYOCEM_RESTRICT dydt, "
           "double *MYOCEM_RESTRICT jac_diag)")
    jac_code = jwriter.write(sig, jac_targets)

    def block_kernel(name, states):
        """The kernel `name` writing the right-hand side, the diagonal and
        the block d f_r / d y_s for r, s in `states` (row-major), and the
        block's pattern: structurally zero entries are neither computed nor
        stored."""
        block, block_extra = system.jacobian([(r, c) for r in states for c in states])
        m = len(states)
        pattern = [0 if block[(r, c)] == ex.NUM_ZERO else 1 for r in states for c in states]
        targets = jac_targets + [(f"jac_block[{i * m + j} * {ld} + c]", block[(r, c)])
                                 for i, r in enumerate(states) for j, c in enumerate(states)
                                 if pattern[i * m + j]]
        sig = (f"void {name}(const std::size_t n_cells, const double t, const double *MYOCEM_RESTRICT y, "
               "const std::size_t ld, const double *MYOCEM_RESTRICT parameters, "
               "const double *MYOCEM_RESTRICT inputs, double *MYOCEM_RESTRICT dydt, "
               "double *MYOCEM_RESTRICT jac_diag, [[maybe_unused]] double *MYOCEM_RESTRICT jac_block)")
        return KernelWriter(system, {**extra, **block_extra}).write(sig, targets), pattern

    # The implicit block.
    implicit = resolve_list(roles.implicit, model.states, "implicit state")
    m = len(implicit)
    block_code, pattern = block_kernel("rhs_and_jacobian", implicit)

    # The block of the adaptive 0D steps: the implicit states and then the
    # `adaptive implicit` ones; the same kernel if there are none.
    extra_states = resolve_list(roles.adaptive_implicit, model.states, "adaptive implicit state")
    for c in extra_states:
        if c in implicit:
            line = next(n for v, n in roles.adaptive_implicit if role(v, "adaptive implicit state", n) == c)
            raise CellMLError(f"{role_path}:{line}: adaptive implicit state '{c}' is in the implicit block already")
    # The blocks' eliminations in straight-line code (null if a block is empty).
    def elimination(name, states, block_pattern):
        if not states:
            return "", "nullptr, nullptr"
        code, _ = block_elimination(name, [model.states.index(c) for c in states], block_pattern)
        return code, f"&factorize_{name}, &solve_{name}"

    lu_code, lu_fields = elimination("implicit", implicit, pattern)
    if extra_states:
        implicit2 = implicit + extra_states
        block2_code, pattern2 = block_kernel("rhs_and_adaptive_jacobian", implicit2)
        lu2_code, lu2_fields = elimination("adaptive_implicit", implicit2, pattern2)
        adaptive_arrays = (c_array("const unsigned", "adaptive_implicit_states",
                                   [model.states.index(c) for c in implicit2], str) + "\n" +
                           c_array("const unsigned char", "adaptive_implicit_pattern", pattern2, str))
        adaptive_fields = (f"{len(implicit2)}, adaptive_implicit_states, adaptive_implicit_pattern, "
                           "&rhs_and_adaptive_jacobian")
    else:
        block2_code = adaptive_arrays = lu2_code = ""
        adaptive_fields = f"{m}, implicit_states, implicit_pattern, &rhs_and_jacobian"
        lu2_fields = lu_fields

    # Outputs: the ionic current (membrane current without stimulus) first.
    cm_tree = ("var", cm)
    iion = ex.neg(ex.mul(cm_tree, ex.substitute(system.rhs[vm], {stim: ex.NUM_ZERO})))
    out_targets = [(f"outputs[0 * {ld} + c]", iion)]
    for k, (label, c) in enumerate(outputs, 1):
        out_targets.append((f"outputs[{k} * {ld} + c]", ("var", c)))
    sig = ("void outputs(const std::size_t n_cells, const double t, const double *MYOCEM_RESTRICT y, "
           "const std::size_t ld, const double *MYOCEM_RESTRICT parameters, "
           "const double *MYOCEM_RESTRICT inputs, double *MYOCEM_RESTRICT outputs)")
    out_code = KernelWriter(system).write(sig, out_targets)

    name = roles.get("name")
    description = roles.single.get("description", ("", 0))[0]
    state_units = [model.units_of(s) for s in model.states]
    out_labels = ["I_ion"] + [l for l, _ in outputs]
    out_units = ["microA_per_cm2"] + [model.units_of(c) for _, c in outputs]
    input_units = [model.units_of(c) for c in inputs]

    src = f"""// Generated by myocem's CellML code generator from
//   {os.path.basename(role_path)} and {os.path.basename(model_path)}
// Do not edit: change the role map or the CellML file and rebuild.
#include <myocem/cell/generated_model.h>

#include <cmath>
#include <cstddef>
#include <limits>

namespace
{{
{c_array("const char *const", "state_names", model.states, c_string)}
{c_array("const char *const", "state_units", state_units, c_string)}
{c_array("const double", "initial_state", [model.initial[s] for s in model.states], cpp_number)}
{c_array("const char *const", "parameter_names", parameters, c_string)}
{c_array("const char *const", "parameter_units", [model.units_of(p) for p in parameters], c_string)}
{c_array("const double", "parameter_defaults", [model.constants[p] for p in parameters], cpp_number)}
{c_array("const char *const", "input_names", input_labels, c_string)}
{c_array("const char *const", "input_units", input_units, c_string)}
{c_array("const char *const", "output_names", out_labels, c_string)}
{c_array("const char *const", "output_units", out_units, c_string)}
{c_array("const unsigned", "implicit_states", [model.states.index(c) for c in implicit], str)}
{c_array("const unsigned char", "implicit_pattern", pattern, str)}
{adaptive_arrays}
{c_array("const myocem::cell::StateRole", "state_roles", state_roles,
         lambda r: "{" + c_string(r[0]) + ", " + str(r[1]) + "}")}

{rhs_code}

{jac_code}

{block_code}

{block2_code}

{lu_code}
{lu2_code}
{out_code}

const myocem::cell::GeneratedModel description{{
  {c_string(name)},
  {c_string(description)},
  {c_string(os.path.basename(model_path))},
  {len(model.states)}, state_names, state_units, initial_state,
  {len(parameters)}, parameter_names, parameter_units, parameter_defaults,
  {len(inputs)}, input_names, input_units,
  {len(out_labels)}, output_names, output_units,
  {len(state_roles)}, state_roles,
  {parameters.index(cm)},
  {m}, implicit_states, implicit_pattern,
  &rhs, &rhs_and_diagonal, &rhs_and_jacobian, &outputs,
  {adaptive_fields},
  {lu_fields},
  {lu2_fields}}};

const bool registered = myocem::cell::register_generated_model(description);
}} // namespace

// A loadable model (a user's shared library) is found through this symbol too.
extern "C" const myocem::cell::GeneratedModel *myocem_cell_model_{identifier(name)[2:]}()
{{
  (void)registered;
  return &description;
}}
"""
    tmp = output_path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(src)
    os.replace(tmp, output_path)


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    try:
        generate(argv[1], argv[2])
    except CellMLError as e:
        sys.stderr.write(f"cellml_to_cpp: error: {e}\n")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
