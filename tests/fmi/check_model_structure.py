#!/usr/bin/python3
"""Checks that a modelDescription.xml is consistent, as the FMI 3.0 and 2.0
standards ask (the export bug importers meet most: a wrong ModelStructure).

  * value references and names are unique; every unit a variable names is
    defined in UnitDefinitions;
  * inputs and parameters have start values; outputs and the independent
    variable have none (FMI 3: initial calculated);
  * ModelStructure lists every output exactly once, in the order of the
    variables, and nothing that is not an output; each dependency names an
    input (FMI 3: by value reference; FMI 2: by 1-based index, ascending);
  * InitialUnknowns: every output (they are all calculated), and (FMI 2) in
    ascending index order.
usage: check_model_structure.py modelDescription.xml...
"""
import sys
import xml.etree.ElementTree as ET


def check_file(path):
    bad = []
    root = ET.parse(path).getroot()
    v3 = root.get("fmiVersion").startswith("3")
    units = {u.get("name") for u in root.iter("Unit")}
    variables = []
    for idx, el in enumerate(root.find("ModelVariables"), start=1):
        typed = el if v3 else list(el)[0]
        variables.append({"index": idx, "name": el.get("name"), "vr": int(el.get("valueReference")),
                          "causality": el.get("causality", "local"), "type": typed.tag,
                          "start": typed.get("start"), "unit": typed.get("unit")})
    names = [v["name"] for v in variables]
    vrs = [(v["type"] if v3 else v["type"], v["vr"]) for v in variables]
    if len(set(names)) != len(names):
        bad.append("variable names repeat")
    if len(set(v["vr"] for v in variables)) != len(variables):
        bad.append("value references repeat")
    for v in variables:
        if v["unit"] and v["unit"] not in units:
            bad.append("%s: unit %s is not defined" % (v["name"], v["unit"]))
        if v["causality"] in ("input", "parameter", "structuralParameter") and v["start"] is None:
            bad.append("%s (%s) has no start value" % (v["name"], v["causality"]))
        if v["causality"] in ("output", "independent") and v["start"] is not None:
            bad.append("%s (%s) has a start value" % (v["name"], v["causality"]))
    ms = root.find("ModelStructure")
    key = "vr" if v3 else "index"
    by_key = {v[key]: v for v in variables}
    outputs = [v[key] for v in variables if v["causality"] == "output"]
    if v3:
        listed = [int(e.get("valueReference")) for e in ms.findall("Output")]
        deps = [(int(e.get("valueReference")), e.get("dependencies")) for e in ms.findall("Output")]
        initial = [int(e.get("valueReference")) for e in ms.findall("InitialUnknown")]
    else:
        listed = [int(e.get("index")) for e in ms.find("Outputs")]
        deps = [(int(e.get("index")), e.get("dependencies")) for e in ms.find("Outputs")]
        initial = [int(e.get("index")) for e in ms.find("InitialUnknowns")]
    if listed != outputs:
        bad.append("ModelStructure outputs %s are not the outputs %s in order" % (listed, outputs))
    for k, d in deps:
        if d is None:
            continue  # "depends on all": allowed, if coarse
        ks = [int(x) for x in d.split()]
        if not v3 and ks != sorted(ks):
            bad.append("%s: dependencies not ascending" % by_key[k]["name"])
        for x in ks:
            if x not in by_key or by_key[x]["causality"] != "input":
                bad.append("%s depends on %s, which is not an input" % (by_key[k]["name"], x))
    if sorted(initial) != sorted(outputs) or (not v3 and initial != sorted(initial)):
        bad.append("InitialUnknowns %s are not the outputs %s%s" %
                   (initial, outputs, "" if v3 else " in ascending order"))
    return bad


def main():
    failed = 0
    for p in sys.argv[1:]:
        bad = check_file(p)
        print(("ok   " if not bad else "FAIL ") + p)
        for b in bad:
            print("     " + b)
        failed += bool(bad)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
