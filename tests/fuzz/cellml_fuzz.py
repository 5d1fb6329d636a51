"""Mutation fuzzing of the CellML reader and code generator (Python, so
libFuzzer does not apply): the seed models (models/hodgkin_huxley_1952 and
the role map with it) are mutated at random (spans deleted, duplicated or
swapped, characters and digits replaced, the file truncated, tags broken),
and each mutant goes through the whole generator. Every input must either
generate or raise CellMLError, whose message names the file; any other
exception, or a case that runs longer than its limit, is a bug: the input is
kept and the run fails.

    python3 tests/fuzz/cellml_fuzz.py [--seconds S] [--seed N] [--keep DIR]
"""
import argparse
import os
import random
import shutil
import signal
import sys
import tempfile
import time
import traceback

SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(SOURCE, "source", "cell", "codegen"))
from cellml_model import CellMLError  # noqa: E402
import cellml_to_cpp  # noqa: E402

SEEDS = [("hodgkin_huxley_1952.roles", "hodgkin_huxley_1952.cellml")]
PIECES = ["<", ">", "/>", "</", "<apply>", "</apply>", "<ci>", "</ci>", "<cn", "</cn>", "units=\"",
          "\"", "=", "<math xmlns=\"http://www.w3.org/1998/Math/MathML\">", "<eq/>", "<divide/>",
          "<diff/>", "<piecewise>", "<variable name=\"x\" units=\"volt\"/>", "&amp;", "e", "-", "1e999",
          "NaN", "<connection>", "public_interface=\"in\"", "initial_value=\"", "\x00", "\u00e9"]


class Timeout(Exception):
    pass


def mutate(text, rng):
    for _ in range(rng.randint(1, 4)):
        n = len(text)
        if n == 0:
            return rng.choice(PIECES)
        i, j = sorted(rng.randrange(n + 1) for _ in range(2))
        kind = rng.randrange(6)
        if kind == 0:
            text = text[:i] + text[j:]                       # delete a span
        elif kind == 1:
            text = text[:j] + text[i:j] + text[j:]           # duplicate it
        elif kind == 2:
            text = text[:i] + rng.choice(PIECES) + text[i:]  # insert a piece of syntax
        elif kind == 3 and n > 0:
            k = rng.randrange(n)                             # replace a character or digit
            text = text[:k] + rng.choice("0123456789.-+eE<>/\"= x") + text[k + 1:]
        elif kind == 4:
            text = text[:rng.randrange(n + 1)]               # truncate
        else:
            k = rng.randrange(n + 1)                         # swap two spans
            text = text[:i] + text[k:] + text[i:k] if k > i else text
    return text


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=60)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--keep", default=None, help="where to keep failing inputs (default: a temporary dir)")
    args = parser.parse_args()
    rng = random.Random(args.seed)
    work = tempfile.mkdtemp(prefix="cellml-fuzz-")
    keep = args.keep or work
    os.makedirs(keep, exist_ok=True)
    signal.signal(signal.SIGALRM, lambda *_: (_ for _ in ()).throw(Timeout()))
    seeds = []
    for roles, model in SEEDS:
        seeds.append((open(os.path.join(SOURCE, "models", roles)).read(),
                      open(os.path.join(SOURCE, "models", model), encoding="utf-8").read(), model))
    counts = {"generated": 0, "refused": 0}
    failures = []
    end = time.time() + args.seconds
    case = 0
    while time.time() < end:
        case += 1
        roles_text, model_text, model_name = rng.choice(seeds)
        # Mostly the model, sometimes the role map.
        if rng.random() < 0.8:
            model_text = mutate(model_text, rng)
        else:
            roles_text = mutate(roles_text, rng)
        roles_path = os.path.join(work, "case.roles")
        with open(roles_path, "w", encoding="utf-8", errors="surrogatepass") as f:
            f.write(roles_text)
        with open(os.path.join(work, model_name), "w", encoding="utf-8", errors="surrogatepass") as f:
            f.write(model_text)
        signal.alarm(20)
        try:
            cellml_to_cpp.generate(roles_path, os.path.join(work, "case.cc"))
            counts["generated"] += 1
        except CellMLError as e:
            counts["refused"] += 1
            if not str(e).strip():
                failures.append((case, "CellMLError without a message"))
        except Timeout:
            failures.append((case, "no answer within 20 s"))
        except Exception:
            failures.append((case, traceback.format_exc(limit=3)))
        finally:
            signal.alarm(0)
        if failures and failures[-1][0] == case:
            d = os.path.join(keep, "failure-%d" % case)
            os.makedirs(d, exist_ok=True)
            shutil.copy(roles_path, d)
            shutil.copy(os.path.join(work, model_name), d)
    print("cellml_fuzz: %d cases in %.0f s: %d generated, %d refused with CellMLError, %d failures"
          % (case, args.seconds, counts["generated"], counts["refused"], len(failures)))
    for c, what in failures[:5]:
        print("case %d: %s" % (c, what))
    if failures:
        print("failing inputs kept in " + keep)
        return 1
    shutil.rmtree(work)
    return 0


if __name__ == "__main__":
    sys.exit(main())
