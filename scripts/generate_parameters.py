#!/usr/bin/python3
"""Writes engine/run/algorithms/parameters.hpp (into the build tree) from schemas/v1/algorithms.json.

One struct per algorithm, a field per parameter it takes, typed from the schema: number ->
double, integer -> int (std::int64_t when its maximum needs it), boolean -> bool, string ->
std::string, enum -> an enum class of its choices, a parameter the algorithm takes as a list
('lists', build's eps) -> std::vector plus whether a list was given. A parameter with a default
is initialised to it; one without, that the algorithm does not require, is a std::optional.
Each struct has a from_json(), for nlohmann's get<T>(), that fills it from parameters the
engine's request module has already validated and defaulted.

The header is made at build time (CMake add_custom_command), never committed: the schema is
the one declaration and nothing can hold a stale copy of it.

Usage: generate_parameters.py SCHEMA OUTPUT
"""
import json
import sys

INT_MAX = 2**31 - 1


def cpp_string(text):
    return json.dumps(text)


def enum_type(name):
    return "choice::" + name


def base_type(name, declaration):
    if "enum" in declaration:
        return enum_type(name)
    kind = declaration["type"]
    if kind == "number":
        return "double"
    if kind == "integer":
        return "int" if declaration.get("maximum", INT_MAX + 1) <= INT_MAX else "std::int64_t"
    if kind == "boolean":
        return "bool"
    if kind == "string":
        return "std::string"
    raise SystemExit(f"parameters.{name}: type {kind!r} has no C++ type here")


def default_literal(name, declaration):
    value = declaration["default"]
    if "enum" in declaration:
        return f"{enum_type(name)}::{value}"
    if declaration["type"] == "boolean":
        return "true" if value else "false"
    if declaration["type"] == "string":
        return cpp_string(value)
    if declaration["type"] == "number":
        return repr(float(value))
    return str(value)


def enums(parameters):
    # Each enum with its name() and from_json() beside it, where argument-dependent lookup (and
    # nlohmann's get<>(), which would otherwise read an enum as its integer) finds them.
    lines = ["namespace choice {", ""]
    for name, declaration in parameters.items():
        values = declaration.get("enum")
        if values is None:
            continue
        cpp = enum_type(name)
        lines += [f"// parameters.{name}, in the schema's order.",
                  f"enum class {name} {{ {', '.join(values)} }};",
                  "",
                  f"// The schema's word for a choice of parameters.{name}.",
                  f"inline std::string_view name({cpp} v) {{",
                  "  switch (v) {"]
        lines += [f"    case {cpp}::{v}: return {cpp_string(v)};" for v in values]
        lines += ["  }", f"  return {cpp_string(values[0])};", "}", "",
                  f"inline void from_json(const nlohmann::json& j, {cpp}& v) {{",
                  "  const std::string& text = j.get_ref<const std::string&>();"]
        lines += [f"  if (text == {cpp_string(v)}) {{ v = {cpp}::{v}; return; }}" for v in values]
        lines += [f"  throw error(status::internal, \"parameters.{name}: '\" + text + \"' is no choice of the schema's\");",
                  "}", ""]
    lines += ["}  // namespace choice", ""]
    return lines


def field(name, declaration, algorithm):
    cpp = base_type(name, declaration)
    lists = algorithm.get("lists", {})
    if name in lists:
        return [f"  std::vector<{cpp}> {name};  // one value, or the list given",
                f"  bool {name}_listed = false;  // given as a list: a result per value, each named by it"]
    if "default" in declaration:
        return [f"  {cpp} {name} = {default_literal(name, declaration)};"]
    if name in algorithm["required"]:
        initial = "" if cpp == "std::string" else "{}"
        return [f"  {cpp} {name}{initial};"]
    return [f"  std::optional<{cpp}> {name};"]


def reader(name, declaration, algorithm):
    cpp = base_type(name, declaration)
    if name in algorithm.get("lists", {}):
        return [f"  if (const auto found = j.find({cpp_string(name)}); found != j.end()) {{",
                f"    p.{name}_listed = found->is_array();",
                f"    if (p.{name}_listed) found->get_to(p.{name});",
                f"    else p.{name} = {{found->get<{cpp}>()}};",
                "  }"]
    return [f"  if (const auto found = j.find({cpp_string(name)}); found != j.end()) p.{name} = found->get<{cpp}>();"]


def structure(algorithm, parameters):
    aid = algorithm["id"]
    names = algorithm["parameters"]
    lines = [f"// The parameters of '{aid}'.",
             f"struct {aid}_params {{",
             f"  static constexpr std::string_view id = {cpp_string(aid)};",
             f"  // The names the schema lists for '{aid}', in its order.",
             f"  static constexpr std::array<std::string_view, {len(names)}> names = {{"]
    lines += [f"      {cpp_string(n)}," for n in names]
    lines.append("  };")
    lines.append("")
    for n in names:
        lines += field(n, parameters[n], algorithm)
    lines.append("};")
    lines.append("")
    lines.append(f"// Fills `p` from validated parameters; one absent keeps its default (or stays empty).")
    lines.append(f"inline void from_json(const nlohmann::json& j, {aid}_params& p) {{")
    for n in names:
        lines += reader(n, parameters[n], algorithm)
    lines.append("}")
    lines.append("")
    return lines


def header(schema):
    parameters = schema["parameters"]
    lines = ["#pragma once",
             "// Generated by scripts/generate_parameters.py from schemas/v1/algorithms.json: do not edit.",
             "// Each algorithm's parameters as a struct, and from_json() to fill it from a validated request.",
             "#include <array>", "#include <cstdint>", "#include <optional>", "#include <string>",
             "#include <string_view>", "#include <vector>", "", "#include <nlohmann/json.hpp>", "",
             '#include "core/error.hpp"', "", "namespace urbandict::run::algorithms {", ""]
    lines += enums(parameters)
    for algorithm in schema["algorithms"]:
        lines += structure(algorithm, parameters)
    lines.append("}  // namespace urbandict::run::algorithms")
    return "\n".join(lines) + "\n"


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    with open(sys.argv[1], encoding="utf-8") as f:
        text = header(json.load(f))
    with open(sys.argv[2], "w", encoding="utf-8") as f:
        f.write(text)


if __name__ == "__main__":
    main()
