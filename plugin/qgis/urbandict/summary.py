"""The few key figures of a report, as lines for the QGIS log: what the CLI's summary shows
first (plugin/cli/main.cpp print_summary), for the algorithms whose result is only the report
(inspect, compare, neighbours). The whole JSON report stays in the REPORT output. Its warnings
are not repeated here: the log heard each as the engine said it.

Only keys that schemas/v1/report.schema.json requires are read; a section that is missing is
left out, never guessed.
"""


def _figure(value, digits=3):
    return ("%.*f" % (digits, value)).rstrip("0").rstrip(".") if isinstance(value, float) else str(value)


def summary_lines(report):
    lines = []
    for role in ("parcels", "buildings"):
        source = report.get("inputs", {}).get(role)
        if source:
            lines.append("%s: %s, layer '%s': %d features, %d accepted, %d rejected" % (
                role, source["path"], source["layer"], source["features"], source["accepted"], source["rejected"]))
    if "structures" in report:
        lines.append("structures: %d" % report["structures"]["count"])
    rejected = report.get("rejected")
    if rejected:
        reasons = ", ".join("%s %d" % kv for kv in sorted(rejected.get("by_reason", {}).items()))
        lines.append("rejected: %d%s" % (rejected["count"], (" (%s)" % reasons) if reasons else ""))
    c = report.get("comparison")
    if c:
        unit = "" if c["units"] == "relative" else " m"
        lines.append("compare: structure %d (fid %d) -> structure %d (fid %d): distance %s%s (%s), rotation %s deg%s" % (
            c["a"]["structure_id"], c["a"]["source_fid"], c["b"]["structure_id"], c["b"]["source_fid"],
            _figure(c["distance"]), unit, c["norm"], _figure(c["rotation_deg"], 2), ", mirrored" if c["mirrored"] else ""))
    n = report.get("neighbours")
    if n:
        unit = "" if n["units"] == "relative" else " m"
        lines.append("neighbours: %d nearest of structure %d (fid %d) among %d" % (
            len(n["neighbours"]), n["query"]["structure_id"], n["query"]["source_fid"], n["structures"]))
        for e in n["neighbours"]:
            lines.append("  structure %d (fid %d): %s%s, rotation %s deg%s" % (
                e["structure_id"], e["source_fid"], _figure(e["distance"]), unit, _figure(e["rotation_deg"], 2),
                ", mirrored" if e["mirrored"] else ""))
    return lines
