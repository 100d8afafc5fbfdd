"""The `mgu` console script: loads the command line, turning a failure to start into one line."""

from __future__ import annotations

import sys


def main() -> int:
    """Run `benchmarks.cli.main.main`; a GL backend that cannot be chosen (e.g. ``MUJOCO_GL=bogus``)
    is refused at import, before the command line exists, as one line and exit status 2."""
    try:
        from benchmarks.cli.main import main as cli_main
    except Exception as exc:  # only the renderer's own start-up refusal: anything else is a bug
        if type(exc).__name__ != "RenderBackendError":
            raise
        print(f"mgu: error: {exc}", file=sys.stderr)
        return 2
    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
