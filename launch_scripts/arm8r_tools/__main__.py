"""``python -m arm8r_tools TOOL [options]``: runs one tool (``--help`` lists them)."""

import importlib
import sys

TOOLS = ["set_goal", "obstacles", "monitor", "record_plot", "demo_client", "mujoco_arm", "record_mcap"]


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    names = {t.replace("_", "-"): t for t in TOOLS} | {t: t for t in TOOLS}
    if not argv or argv[0] not in names:
        print("usage: python -m arm8r_tools {" + ",".join(t.replace("_", "-") for t in TOOLS)
              + "} [options]   (TOOL --help for each)", file=sys.stderr)
        return 0 if argv[:1] in (["-h"], ["--help"]) else 2
    return importlib.import_module(f"arm8r_tools.{names[argv[0]]}").main(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
