#!/usr/bin/env python3
"""The layers of hilsim, and the check that no file includes upward.

Every C file and header under src/, include/hilsim/ and ecu/ belongs to
exactly one layer below; a layer may include its own files and those of
the layers it uses, directly or through them. A file no layer claims, a
layer that claims a file twice, or an include that goes the wrong way is
an error, which the build reports (the `layers` target runs this on every
build) with the file, the line and the header.

    check_layers.py SOURCE_DIR [--stamp FILE]   check; touch FILE when clean
    check_layers.py SOURCE_DIR --graph          the layers and their uses,
                                                as docs/architecture.md draws them
"""

from __future__ import annotations

import fnmatch
import re
import sys
from pathlib import Path

# name, the layers it uses directly, the files it holds (globs from the
# source root), bottom up. docs/architecture.md's "Layers, as the build
# checks them" block is --graph's output.
LAYERS = [
    ("base", [], ["include/hilsim/status.h", "include/hilsim/units.h", "src/util/hs_status.c",
                  "src/util/hs_format.[ch]", "src/util/hs_parse.[ch]", "src/util/hs_csv.[ch]",
                  "src/util/hs_registry.[ch]",
                  "src/util/hs_clock.h", "src/util/hs_rng.h"]),
    ("wire", ["base"], ["include/hilsim/proto.h", "include/hilsim/cobs.h", "include/hilsim/crc32.h",
                        "include/hilsim/ecu_params.h", "src/wire/*"]),
    ("ctl", ["wire"], ["include/hilsim/ctl.h", "src/ctl/*"]),
    ("profile", ["ctl"], ["include/hilsim/profile.h", "src/util/hs_profile.c"]),
    ("transport", ["wire"], ["include/hilsim/transport.h", "src/link/hs_transport.c",
                             "src/link/hs_udp.c", "src/link/hs_serial.c",
                             "src/link/hs_transport_impl.h"]),
    ("ecu-client", ["ctl", "transport"], ["include/hilsim/ecu.h", "src/ecu/*"]),
    ("plant", ["base"], ["include/hilsim/motor.h", "include/hilsim/solver.h",
                         "include/hilsim/encoder.h", "include/hilsim/plant.h",
                         "include/hilsim/plant_model.h", "include/hilsim/plant_file.h",
                         "src/plant/*"]),
    ("config", ["plant"], ["include/hilsim/config.h", "src/config/*"]),
    ("rt", ["base"], ["include/hilsim/engine.h", "include/hilsim/stats.h", "src/rt/*"]),
    ("link", ["transport", "wire", "rt"], ["include/hilsim/link.h", "src/link/hs_link.c"]),
    ("endpoint", ["wire"], ["include/hilsim/endpoint.h", "src/endpoint/hs_endpoint.c",
                            "src/endpoint/hs_endpoint_kinds.h", "src/endpoint/hs_ep_null.c",
                            "src/endpoint/hs_ep_loopback.c"]),
    ("hil", ["endpoint", "rt", "config", "profile"], ["include/hilsim/hil.h",
                                                      "include/hilsim/record.h",
                                                      "include/hilsim/trace.h", "src/hil/*"]),
    ("bench", ["hil", "link"], ["include/hilsim/bench.h", "src/bench/*"]),
    ("ecus", ["hil", "link", "ctl"], ["include/hilsim/ecu_process.h", "include/hilsim/inproc_ecu.h",
                                      "include/hilsim/ecu_plugin.h", "include/hilsim/refecu.h",
                                      "include/hilsim/target.h", "src/endpoint/hs_target.c",
                                      "src/endpoint/hs_ep_wire.c", "src/endpoint/hs_ep_spawn.c",
                                      "src/endpoint/hs_ep_inproc.c", "src/endpoint/hs_refecu.c"]),
    ("can", ["hil"], ["include/hilsim/dbc.h", "include/hilsim/canmap.h",
                      "include/hilsim/socketcan.h", "include/hilsim/canlink.h", "src/can/*",
                      "src/endpoint/hs_ep_can.c"]),
    ("scenario", ["ecus", "bench"], ["include/hilsim/scenario.h", "include/hilsim/metrics.h",
                                          "include/hilsim/live.h", "src/scenario/*"]),
    ("session", ["scenario"], ["include/hilsim/session.h", "src/session/hs_session.c"]),
    ("campaign", ["config"], ["include/hilsim/campaign.h", "src/campaign/hs_campaign.c"]),
    ("campaign-run", ["scenario", "campaign"], ["include/hilsim/campaign_run.h",
                                                "include/hilsim/run_result.h",
                                                "include/hilsim/junit.h",
                                                "src/campaign/hs_campaign_run.c",
                                                "src/campaign/hs_run_result.c",
                                                "src/campaign/hs_junit.c"]),
    ("ident", ["plant"], ["include/hilsim/ident.h", "src/ident/*"]),
    ("fmi", ["hil"], ["include/hilsim/fmu.h", "include/hilsim/fmu_plant.h", "src/fmi/*",
                      "src/fmi/*/*"]),
    ("web", ["scenario"], ["include/hilsim/web.h", "src/web/*.[ch]"]),
    ("pil", ["ecus"], ["include/hilsim/pil.h", "src/pil/*"]),
    # the ABI table lays out every mirrored struct: it sees the headers of
    # all the libraries (their layout only; it calls nothing in them)
    ("abi", ["session", "campaign-run", "can", "ident", "fmi", "web"], ["include/hilsim/abi.h",
                                                            "src/session/hs_abi.c",
                                                            "src/session/hs_abi_fields.h"]),
    ("programs", ["abi", "ecu-client", "campaign-run", "pil"], ["src/cli/*", "ecu/*"]),
]

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def closure() -> dict:
    uses = {name: set(u) for name, u, _ in LAYERS}
    order = [name for name, _, _ in LAYERS]
    out = {}
    for name in order:  # bottom up: what a layer uses is already closed
        seen = set(uses[name])
        for u in uses[name]:
            if u not in out:
                raise SystemExit(f"check_layers.py: layer {name} uses {u}, which is not below it")
            seen |= out[u]
        out[name] = seen
    return out


def files(root: Path) -> list:
    out = []
    for top in ("src", "include/hilsim", "ecu"):
        for p in sorted((root / top).rglob("*")):
            if p.suffix in (".c", ".h") and "node_modules" not in p.parts:
                out.append(p.relative_to(root).as_posix())
    return out


def owners(all_files: list) -> tuple:
    owner, errors = {}, []
    for f in all_files:
        hits = [name for name, _, globs in LAYERS if any(fnmatch.fnmatchcase(f, g) for g in globs)]
        if len(hits) != 1:
            errors.append(f"{f}: claimed by {len(hits)} layers ({', '.join(hits) or 'none'}): "
                          "add it to one in scripts/check_layers.py")
        else:
            owner[f] = hits[0]
    return owner, errors


def resolve(root: Path, f: str, inc: str):
    if inc.startswith("hilsim/"):
        return "include/" + inc
    for base in ((root / f).parent, root / "src/util"):
        p = (base / inc).resolve()
        if p.is_file():
            try:
                return p.relative_to(root.resolve()).as_posix()
            except ValueError:
                return None
    return None  # generated (build/generated) or a system header in quotes


def check(root: Path) -> list:
    all_files = files(root)
    owner, errors = owners(all_files)
    may = closure()
    for f in all_files:
        if f not in owner:
            continue
        me = owner[f]
        for n, line in enumerate((root / f).read_text(errors="replace").splitlines(), 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            target = resolve(root, f, m.group(1))
            if target is None or target not in owner:
                continue
            them = owner[target]
            if them != me and them not in may[me]:
                errors.append(f"{f}:{n}: #include \"{m.group(1)}\": layer {me} may not include "
                              f"layer {them} (it uses {', '.join(sorted(may[me])) or 'nothing'})")
    return errors


def graph() -> str:
    return "\n".join(f"{name:<11} uses {', '.join(u) if u else '-'}" for name, u, _ in LAYERS)


def main(argv: list) -> int:
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(argv) >= 2 else 2
    root = Path(argv[1])
    if "--graph" in argv:
        print(graph())
        return 0
    errors = check(root)
    doc = (root / "docs/architecture.md").read_text()
    block = re.search(r"<!-- layers: scripts/check_layers.py --graph -->\n```\n(.*?)```", doc, re.S)
    if not block or block.group(1).rstrip("\n") != graph():
        errors.append("docs/architecture.md: its layers block is not what "
                      "'scripts/check_layers.py . --graph' prints: paste that in")
    for e in errors:
        print(f"layers: {e}", file=sys.stderr)
    if errors:
        return 1
    if "--stamp" in argv:
        Path(argv[argv.index("--stamp") + 1]).touch()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
