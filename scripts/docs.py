#!/usr/bin/python3
"""Regenerate (or, with --check, verify) the generated blocks of the Markdown docs.

A generated block starts with an HTML comment on a line of its own:

  <!-- generated: console -->         followed by a fenced block. Its `$ ` lines (with their
                                       `\\` continuation lines) are commands; everything else
                                       in the fence is their output, which is rewritten.
  <!-- generated: console fails -->   the same, for commands that are meant to exit non-zero.
  <!-- generated: include PATH -->    followed by a fenced block: the file PATH (from the
                                       repository root), so a program the docs show is the one
                                       their commands compile.
  <!-- generated: options ALG -->     the options table of algorithm ALG, up to
                                       <!-- end generated -->.
  <!-- generated: algorithms -->      the table of every algorithm, up to <!-- end generated -->.
  <!-- generated: qgis-algorithms --> the same with the QGIS ids and toolbox names.
  <!-- generated: qgis-parameters --> every parameter as the QGIS form shows it.
  <!-- generated: layers ALG -->       the layers ALG writes (schemas/v1/layers.json).

Tables come from schemas/v1/algorithms.json (and the toolbox names from the QGIS plugin's
algorithm.py), so a new algorithm or parameter appears in the docs by running this script.

Commands run with bash from the repository root, in the order they appear in each file, one
file at a time (a block may use what an earlier block of the same file wrote). `urbandict`
and `build/plugin/cli/urbandict` are the CLI given by --cli. Everything a command writes
under /tmp/ goes to a private temporary directory instead (one per Markdown file), removed
afterwards; stdout and stderr are quoted together. `build/plugin/` (and `$PWD/build/plugin/`)
in a command is the build directory of that CLI, so the C ABI example links the library the
CLI was built with. Normalisations, applied to every output and nothing else:
  - the private temporary directory is shown as /tmp;
  - blanks at the end of a line are dropped (Markdown does not show them);
  - a size printed as `(N bytes)` is shown as `(… bytes)`: such a file (the HTML report)
    records the path it was written to, so its size depends on the temporary directory.
Nothing else is changed: what a block shows is what the command prints, bit for bit.

Usage: scripts/docs.py [--check] [--cli PATH] [FILE.md ...]
With no files: README.md and every docs/*.md. --check rewrites nothing and exits 1 naming
every block that differs, with a diff.
"""

import argparse
import ast
import concurrent.futures
import difflib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCHEMA = os.path.join(ROOT, "schemas", "v1", "algorithms.json")
LAYERS_SCHEMA = os.path.join(ROOT, "schemas", "v1", "layers.json")
QGIS_ALGORITHM_PY = os.path.join(ROOT, "plugin", "qgis", "urbandict", "algorithm.py")
DOC_CLI = "build/plugin/cli/urbandict"

MARK = re.compile(r"^<!-- generated: ([a-z-]+)((?: [A-Za-z0-9_./-]+)*) -->$")
BUILD_PLUGIN = re.compile(r"(?:\$PWD/)?build/plugin/")
END = "<!-- end generated -->"
FENCE = re.compile(r"^(```+|~~~+)")
BYTES = re.compile(r"\(\d+ bytes\)")
# Each command's limit: the docs quote the sample cities, whose builds take seconds.
COMMAND_TIMEOUT_S = 120


class DocError(Exception):
    pass


# ---------------------------------------------------------------------------------------------
# Tables from the schema


def load_schema():
    with open(SCHEMA, encoding="utf-8") as f:
        return json.load(f)


def toolbox_names():
    """The plugin's _DISPLAY_NAMES, read without importing QGIS."""
    with open(QGIS_ALGORITHM_PY, encoding="utf-8") as f:
        tree = ast.parse(f.read())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "_DISPLAY_NAMES" for t in node.targets):
            return ast.literal_eval(node.value)
    return {}


def cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def number_text(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return f"{value:.1f}"
    return str(value)


def type_text(spec):
    t = spec["type"]
    if t == "boolean":
        return "boolean (flag)"
    if "enum" in spec:
        return "choice"
    return t


def default_text(spec):
    if "default" not in spec:
        return "—"
    return f"`{number_text(spec['default'])}`"


def range_text(spec, list_max=None):
    parts = []
    if "enum" in spec:
        parts.append(", ".join(f"`{v}`" for v in spec["enum"]))
    if "exclusiveMinimum" in spec:
        parts.append(f"> {number_text(spec['exclusiveMinimum'])}")
    elif "minimum" in spec and spec["minimum"] > -2**63:
        parts.append(f"≥ {number_text(spec['minimum'])}")
    if "maximum" in spec and spec["maximum"] < 2**63 - 1:
        parts.append(f"≤ {number_text(spec['maximum'])}")
    if "multipleOf" in spec:
        parts.append(f"a multiple of {number_text(spec['multipleOf'])}")
    if "maxLength" in spec:
        parts.append(f"at most {spec['maxLength']} bytes")
    text = ", ".join(parts) if parts else "—"
    if list_max:
        text += f"; a list `a,b,c` of 1 to {list_max} values"
    return text


def qgis_id(name, spec):
    """The QGIS plugin's name of a parameter (plugin/qgis/urbandict/parameters.py): the
    engine's in upper case; none for a layer name (the layer chosen in QGIS carries it) or
    the permission to overwrite (QGIS's save dialog gives it)."""
    if spec.get("role") in ("layer_name", "overwrite"):
        return "—"
    return f"`{name.upper()}`"


def option_text(spec):
    names = [spec["cli"]]
    if "cli_short" in spec:
        names.insert(0, spec["cli_short"])
    return ", ".join(f"`{n}`" for n in names)


def algorithm(schema, alg_id):
    for alg in schema["algorithms"]:
        if alg["id"] == alg_id:
            return alg
    raise DocError(f"no algorithm '{alg_id}' in {os.path.relpath(SCHEMA, ROOT)}")


def need_text(alg, name):
    if name in alg.get("required", []):
        return "required"
    for group in alg.get("one_of_required", []):
        if name in group and len(group) > 1:
            others = ", ".join(f"`{p}`" for p in group if p != name)
            return f"this or {others}"
    return "—"


def options_table(schema, args):
    if len(args) != 1:
        raise DocError("options takes one algorithm id")
    alg = algorithm(schema, args[0])
    params = schema["parameters"]
    rows = ["| option | parameter id | QGIS id | type | default | range | needed | description |",
            "|---|---|---|---|---|---|---|---|"]
    for name in alg["parameters"]:
        spec = params[name]
        rows.append("| " + " | ".join([
            option_text(spec), f"`{name}`", qgis_id(name, spec), type_text(spec),
            default_text(spec), range_text(spec, alg.get("lists", {}).get(name)),
            need_text(alg, name), cell(spec["description"])]) + " |")
    return rows


def algorithms_table(schema, args):
    rows = ["| command | what |", "|---|---|"]
    for alg in schema["algorithms"]:
        rows.append(f"| `urbandict {alg['id']}` | {cell(alg['description'])} |")
    return rows


def qgis_algorithms_table(schema, args):
    names = toolbox_names()
    rows = ["| id | toolbox name | what |", "|---|---|---|"]
    for alg in schema["algorithms"]:
        rows.append(f"| `urbandict:{alg['id']}` | {cell(names.get(alg['id'], alg['id']))} | "
                    f"{cell(alg['description'])} |")
    return rows


def qgis_parameters_table(schema, args):
    users = {}
    for alg in schema["algorithms"]:
        for name in alg["parameters"]:
            users.setdefault(name, []).append(alg["id"])
    rows = ["| QGIS id | label | type | default | range | in |", "|---|---|---|---|---|---|"]
    for name, spec in schema["parameters"].items():
        if name not in users or qgis_id(name, spec) == "—":
            continue
        rows.append("| " + " | ".join([
            f"`{name.upper()}`", cell(spec["title"]), type_text(spec), default_text(spec),
            range_text(spec), ", ".join(users[name])]) + " |")
    return rows


def layers_table(schema, args):
    if len(args) != 1:
        raise DocError("layers takes one algorithm id")
    with open(LAYERS_SCHEMA, encoding="utf-8") as f:
        layers = json.load(f)["layers"]
    rows = ["| layer | geometry | what |", "|---|---|---|"]
    for name in algorithm(schema, args[0])["outputs"]:
        spec = layers[name]
        geometry = spec.get("geometry")
        geometry = {None: "none (a table)", "None": "none (a table)",
                    "Geometry": "any (as read)"}.get(geometry, geometry)
        rows.append(f"| `{name}` | {cell(geometry)} | "
                    f"{cell(spec['description'])} |")
    return rows


TABLES = {
    "layers": layers_table,
    "options": options_table,
    "algorithms": algorithms_table,
    "qgis-algorithms": qgis_algorithms_table,
    "qgis-parameters": qgis_parameters_table,
}


# ---------------------------------------------------------------------------------------------
# Console blocks


class Runner:
    """Runs one Markdown file's commands, in order, in one private temporary directory."""

    def __init__(self, cli):
        self.cli = cli
        self.build_plugin = os.path.dirname(os.path.dirname(cli)) + "/"
        self.tmp = tempfile.mkdtemp(prefix="urbandict-docs-")
        self.bin = os.path.join(self.tmp, ".bin")
        os.mkdir(self.bin)
        os.symlink(cli, os.path.join(self.bin, "urbandict"))
        self.env = dict(os.environ, LC_ALL="C.UTF-8", TZ="UTC",
                        PATH=self.bin + os.pathsep + os.environ.get("PATH", ""))

    def close(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def run(self, command, may_fail):
        text = command.replace("/tmp/", self.tmp + "/").replace(DOC_CLI, "\0")
        text = BUILD_PLUGIN.sub(lambda m: self.build_plugin, text).replace("\0", self.cli)
        # The folders a command writes into under /tmp exist, as they would on a machine
        # where the reader made them.
        for path in re.findall(re.escape(self.tmp) + r"/[^\s'\"]+", text):
            os.makedirs(os.path.dirname(path), exist_ok=True)
        proc = subprocess.run(["bash", "-o", "pipefail", "-c", text], cwd=ROOT, env=self.env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              timeout=COMMAND_TIMEOUT_S)
        out = proc.stdout.decode("utf-8", errors="replace")
        if proc.returncode != 0 and not may_fail:
            raise DocError(f"`{command}` exited {proc.returncode} (mark the block "
                           f"'console fails' if it is meant to):\n{out}")
        out = out.replace(self.tmp, "/tmp").replace(self.cli, DOC_CLI)
        out = out.replace(self.build_plugin, "build/plugin/")
        # A result records its inputs' absolute paths, and paths relative to itself: both name
        # the checkout, which the docs show as /path/to/urbandict. A relative one climbs from a
        # result under the private directory, one level deeper than the /tmp the docs show.
        out = re.sub(r"\.\./((?:\.\./)*)" + re.escape(ROOT.lstrip("/")) + "/", r"\1path/to/urbandict/", out)
        out = out.replace(ROOT + "/", "/path/to/urbandict/")
        out = BYTES.sub("(… bytes)", out)
        return [line.rstrip() for line in out.splitlines()]


def commands_of(body):
    """The commands of a console block: `$ ` lines with their continuation lines."""
    commands, current = [], None
    for line in body:
        if current is not None:
            current.append(line)
        elif line.startswith("$ "):
            current = [line]
        if current is not None and not line.endswith("\\"):
            commands.append(current)
            current = None
    if current is not None:
        commands.append(current)
    return commands


def included(args):
    if len(args) != 1:
        raise DocError("include takes one path")
    with open(os.path.join(ROOT, args[0]), encoding="utf-8") as f:
        return f.read().rstrip("\n").split("\n")


def console_block(runner, body, may_fail):
    out = []
    for lines in commands_of(body):
        out.extend(lines)
        command = "\n".join(lines)[2:]
        out.extend(runner.run(command, may_fail))
    return out


# ---------------------------------------------------------------------------------------------
# Files


def process(path, cli, schema):
    """Returns (new text, [(line, old block, new block)]) for one Markdown file."""
    with open(path, encoding="utf-8") as f:
        lines = f.read().split("\n")
    out, changes, runner, i = [], [], None, 0
    try:
        while i < len(lines):
            line = lines[i]
            out.append(line)
            m = MARK.match(line)
            i += 1
            if not m:
                continue
            kind, args = m.group(1), m.group(2).split()
            where = i
            if kind in ("console", "include"):
                if i >= len(lines) or not FENCE.match(lines[i]):
                    raise DocError(f"{path}:{where}: a console block needs a fence on the "
                                   "next line")
                fence = FENCE.match(lines[i]).group(1)
                end = i + 1
                while end < len(lines) and lines[end].rstrip() != fence:
                    end += 1
                if end == len(lines):
                    raise DocError(f"{path}:{where}: the fence is not closed")
                old = lines[i + 1:end]
                if kind == "include":
                    new = included(args)
                else:
                    if runner is None:
                        runner = Runner(cli)
                    new = console_block(runner, old, "fails" in args)
                out.append(lines[i])
                out.extend(new)
                out.append(lines[end])
                i = end + 1
            elif kind in TABLES:
                end = i
                while end < len(lines) and lines[end] != END:
                    end += 1
                if end == len(lines):
                    raise DocError(f"{path}:{where}: no '{END}' after the block")
                old = lines[i:end]
                new = TABLES[kind](schema, args)
                out.extend(new)
                out.append(END)
                i = end + 1
            else:
                raise DocError(f"{path}:{where}: unknown generated block '{kind}'")
            if old != new:
                changes.append((where, old, new))
    finally:
        if runner is not None:
            runner.close()
    return "\n".join(out), changes


def default_files():
    docs = os.path.join(ROOT, "docs")
    return [os.path.join(ROOT, "README.md")] + sorted(
        os.path.join(docs, n) for n in os.listdir(docs) if n.endswith(".md"))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true",
                        help="rewrite nothing; exit 1 naming every block that is not current")
    parser.add_argument("--cli", default=os.path.join(ROOT, DOC_CLI),
                        help="the urbandict CLI to run (default: %(default)s)")
    parser.add_argument("--jobs", type=int, default=2, help="Markdown files run at a time")
    parser.add_argument("files", nargs="*")
    a = parser.parse_args()
    cli = os.path.abspath(a.cli)
    if not os.access(cli, os.X_OK):
        sys.exit(f"docs.py: the CLI '{cli}' is not an executable (build first, or give --cli)")
    schema = load_schema()
    files = [os.path.abspath(f) for f in a.files] or default_files()

    failed = 0
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        jobs = {f: pool.submit(process, f, cli, schema) for f in files}
        for path, job in jobs.items():
            rel = os.path.relpath(path, ROOT)
            try:
                text, changes = job.result()
            except (DocError, subprocess.TimeoutExpired) as e:
                print(f"{rel}: error: {e}", file=sys.stderr)
                failed += 1
                continue
            if not changes:
                continue
            if a.check:
                failed += 1
                for where, old, new in changes:
                    print(f"{rel}:{where}: the generated block is not current "
                          f"(run scripts/docs.py to regenerate it)")
                    sys.stdout.writelines(difflib.unified_diff(
                        [l + "\n" for l in old], [l + "\n" for l in new],
                        f"{rel} (as written)", f"{rel} (as generated)"))
            else:
                with open(path, "w", encoding="utf-8") as f:
                    f.write(text)
                print(f"{rel}: {len(changes)} block(s) regenerated")
    if failed:
        sys.exit(1)


if __name__ == "__main__":
    main()
