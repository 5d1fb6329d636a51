"""Checks that every parameter entry is read in the file that declares it:
for each `declare_entry("NAME", ...)` with a literal name in source/, the
same file must contain a `get("NAME")` (or get_double, get_integer,
get_bool). A shared declaration (a class's declare_parameters) is then
matched by the same class's parse_parameters, and no study can declare an
entry through a shared function and leave it unread: `Cell model/Initial
state file` was declared for every study and read by the single-cell
study alone, so the others ignored it without a word. Prints each entry
with its file and line and exits 1 if there is one.

    python3 check_entries_read.py SOURCE_DIR
"""
import os
import re
import sys

DECLARE = re.compile(r'declare_entry\(\s*"([^"]+)"')

# Entries read from the .prm text before the ParameterHandler exists
# (ParameterFile::top_level_value): they are declared so that the file
# is accepted and documented.
READ_FROM_TEXT = {
    ("source/app/application.cc", "Study type"),
    ("source/app/application.cc", "Additional shared libraries"),
}


def unread(root):
    found = []
    for directory, _, files in os.walk(os.path.join(root, "source")):
        for name in sorted(files):
            if not name.endswith((".cc", ".h")):
                continue
            path = os.path.join(directory, name)
            relative = os.path.relpath(path, root)
            with open(path, encoding="utf-8") as f:
                text = f.read()
            for match in DECLARE.finditer(text):
                entry = match.group(1)
                if (relative, entry) in READ_FROM_TEXT:
                    continue
                get = re.compile(r'get(?:_double|_integer|_bool)?\(\s*"' + re.escape(entry) + r'"')
                if not get.search(text):
                    line = text.count("\n", 0, match.start()) + 1
                    found.append(f"{relative}:{line}: entry '{entry}' is declared here and not read here")
    return found


if __name__ == "__main__":
    problems = unread(sys.argv[1])
    for p in problems:
        print(p)
    sys.exit(1 if problems else 0)
