"""Checks that each layer of myocem includes only the layers below it
(doc/architecture.md): every `#include <myocem/LAYER/...>` in
include/myocem/L/ and source/L/ must name L itself or one of the layers L
depends on. Prints each offending include with its file and line and exits
1 if there is one.

    python3 check_layers.py SOURCE_DIR
"""
import os
import re
import sys

# Direct dependencies; what they depend on is allowed too.
DEPENDS_ON = {
    "base": [],
    "io": ["base"],
    "cell": ["base", "io"],
    "fibers": ["cell"],
    "mechanics": ["base", "io"],
    "coupling": ["fibers", "mechanics"],
    "emg": ["base", "io"],
    "studies": ["coupling", "emg"],
    "app": ["studies"],
}

INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]myocem/([a-z_]+)/')


def allowed(layer):
    seen, todo = {layer}, [layer]
    while todo:
        for below in DEPENDS_ON[todo.pop()]:
            if below not in seen:
                seen.add(below)
                todo.append(below)
    return seen


def main(source_dir):
    bad = []
    for root in ("include/myocem", "source"):
        for layer in sorted(os.listdir(os.path.join(source_dir, root))):
            top = os.path.join(source_dir, root, layer)
            if not os.path.isdir(top):
                continue
            if layer not in DEPENDS_ON:
                bad.append("%s: a layer that doc/architecture.md and this check do not know" % top)
                continue
            ok = allowed(layer)
            for folder, _, files in os.walk(top):
                for name in sorted(files):
                    if not name.endswith((".h", ".cc")):
                        continue
                    path = os.path.join(folder, name)
                    with open(path, encoding="utf-8") as f:
                        for number, line in enumerate(f, 1):
                            m = INCLUDE.match(line)
                            if m and m.group(1) not in ok:
                                bad.append("%s:%d: layer '%s' includes layer '%s'"
                                           % (os.path.relpath(path, source_dir), number, layer, m.group(1)))
    for line in bad:
        print(line)
    print("layering: %d offending includes" % len(bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
