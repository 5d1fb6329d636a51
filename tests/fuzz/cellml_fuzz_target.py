"""The CellML reader and code generator as a fuzz target, driven by libFuzzer
through fuzz/cellml_fuzzer.cc (an embedded Python interpreter whose line
coverage libFuzzer sees).

An input is a role map and a CellML model, separated by a line SEPARATOR;
without one, the whole input is the model, with the Hodgkin & Huxley role
map. Both go through the whole generator, which must either generate C++ or
raise CellMLError with a message; any other exception is a bug.

    python3 tests/fuzz/cellml_fuzz_target.py --write-seeds DIR

writes the seed corpus (the shipped Hodgkin & Huxley model, with and
without its role map) into DIR, from models/, so that it is not a copy.
"""
import os
import sys
import tempfile

SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(SOURCE, "source", "cell", "codegen"))
from cellml_model import CellMLError  # noqa: E402
import cellml_to_cpp  # noqa: E402

SEPARATOR = b"\n=== model ===\n"
MODEL_NAME = "hodgkin_huxley_1952.cellml"
with open(os.path.join(SOURCE, "models", "hodgkin_huxley_1952.roles"), "rb") as f:
    DEFAULT_ROLES = f.read()
with open(os.path.join(SOURCE, "models", MODEL_NAME), "rb") as f:
    DEFAULT_MODEL = f.read()
WORK = None


def test_one(data):
    """Runs one input; returns normally if it generated or was refused."""
    global WORK
    WORK = WORK or tempfile.mkdtemp(prefix="cellml-fuzz-")
    roles, separator, model = data.partition(SEPARATOR)
    if not separator:
        roles, model = DEFAULT_ROLES, data
    roles_path = os.path.join(WORK, "case.roles")
    with open(roles_path, "wb") as f:
        f.write(roles)
    with open(os.path.join(WORK, MODEL_NAME), "wb") as f:
        f.write(model)
    try:
        cellml_to_cpp.generate(roles_path, os.path.join(WORK, "case.cc"))
    except CellMLError as e:
        if not str(e).strip():
            raise AssertionError("CellMLError without a message")


def write_seeds(directory):
    os.makedirs(directory, exist_ok=True)
    with open(os.path.join(directory, "hodgkin_huxley_1952"), "wb") as f:
        f.write(DEFAULT_ROLES + SEPARATOR + DEFAULT_MODEL)
    with open(os.path.join(directory, "hodgkin_huxley_1952_model_only"), "wb") as f:
        f.write(DEFAULT_MODEL)


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "--write-seeds":
        sys.exit("usage: cellml_fuzz_target.py --write-seeds DIR")
    write_seeds(sys.argv[2])
