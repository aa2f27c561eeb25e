#!/usr/bin/python3
"""Writes the status codes (schemas/v1/status.json) and the release version (CMakeLists.txt's
project(VERSION)) into the marked blocks of the files that must hold them.

The blocks are rewritten in committed files, not generated into the build tree: urbandict.h is
the C ABI's contract and stays a readable header a user reads in the repository or the install
(as sqlite3.h is), and the Python binding is a single file that runs without a build. Each block
lies between a BEGIN GENERATED and an END GENERATED line naming it.

Usage:
  scripts/generate_status.py           # rewrite the blocks that are stale
  scripts/generate_status.py --check   # rewrite nothing; exit 1 naming each stale block, with a diff
"""
import difflib
import json
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOURCE = "scripts/generate_status.py from schemas/v1/status.json"
VERSION_SOURCE = "scripts/generate_status.py from CMakeLists.txt's project(VERSION)"


def codes():
    with open(os.path.join(ROOT, "schemas/v1/status.json"), encoding="utf-8") as f:
        return json.load(f)["codes"]


def version():
    with open(os.path.join(ROOT, "CMakeLists.txt"), encoding="utf-8") as f:
        found = re.search(r"project\(urbandict VERSION (\d+)\.(\d+)\.(\d+)", f.read())
    if not found:
        raise SystemExit("CMakeLists.txt: no project(urbandict VERSION x.y.z)")
    return tuple(int(part) for part in found.groups())


def header_codes():
    return [f"#define {'UD_' + c['name']:<18}{c['value']:>2}  /* {c['meaning']} */" for c in codes()]


def header_version():
    major, minor, patch = version()
    return [f'#define UD_VERSION        "{major}.{minor}.{patch}"',
            f"#define UD_VERSION_MAJOR  {major}",
            f"#define UD_VERSION_MINOR  {minor}",
            f"#define UD_VERSION_PATCH  {patch}"]


def errstr_cases():
    return [f"    case UD_{c['name']}: return {json.dumps(c['words'])};" for c in codes()]


def engine_enum():
    return [f"  {c['enum']} = {c['value']}," for c in codes()]


def python_codes():
    return [f"{c['name']} = {c['value']}" for c in codes()]


def python_words():
    return [f"    {c['name']}: {json.dumps(c['words'])}," for c in codes()]


# file -> (comment opener, comment closer, {block name: lines})
BLOCKS = {
    "plugin/capi/urbandict.h": ("/*", " */", {"version": header_version, "status codes": header_codes}),
    "plugin/capi/urbandict.cpp": ("//", "", {"status words": errstr_cases}),
    "engine/core/error.hpp": ("//", "", {"status codes": engine_enum}),
    "plugin/python/urbandict.py": ("#", "", {"status codes": python_codes, "status words": python_words}),
}


def regenerated(path, text):
    opener, closer, blocks = BLOCKS[path]
    for name, lines in blocks.items():
        pattern = re.compile(
            r"(?P<indent>[ \t]*)" + re.escape(f"{opener} BEGIN GENERATED {name}") + r"[^\n]*\n(?P<body>.*?)"
            r"(?P<end>[ \t]*" + re.escape(f"{opener} END GENERATED {name}") + r"[^\n]*\n)", re.S)
        found = pattern.search(text)
        if not found:
            raise SystemExit(f"{path}: no '{opener} BEGIN GENERATED {name}' ... '{opener} END GENERATED {name}' block")
        source = VERSION_SOURCE if name == "version" else SOURCE
        begin = f"{found.group('indent')}{opener} BEGIN GENERATED {name}: {source}{closer}\n"
        body = "".join(line + "\n" for line in lines())
        text = text[:found.start()] + begin + body + found.group("end") + text[found.end():]
    return text


def main():
    check = sys.argv[1:] == ["--check"]
    if sys.argv[1:] not in ([], ["--check"]):
        raise SystemExit(__doc__)
    stale = 0
    for path in BLOCKS:
        full = os.path.join(ROOT, path)
        with open(full, encoding="utf-8") as f:
            text = f.read()
        new = regenerated(path, text)
        if new == text:
            continue
        stale += 1
        if check:
            print(f"{path}: a generated block is stale; run scripts/generate_status.py", file=sys.stderr)
            sys.stderr.writelines(difflib.unified_diff(text.splitlines(True), new.splitlines(True), path, path + " (generated)"))
        else:
            with open(full, "w", encoding="utf-8") as f:
                f.write(new)
            print(f"rewrote {path}")
    if check and stale:
        sys.exit(1)


if __name__ == "__main__":
    main()
