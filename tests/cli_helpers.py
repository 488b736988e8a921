"""Running the command line in process, as the tests do."""

from __future__ import annotations

from typing import Any

from rollnip._cli import main


def run(args: list[str], capsys: Any) -> tuple[int, str, str]:
    """``rollnip ARGS`` in this process: (exit code, stdout, stderr)."""
    try:
        main(args)
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err
