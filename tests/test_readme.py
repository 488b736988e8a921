"""Every command and snippet in the README runs as written, with the shipped files."""

from __future__ import annotations

import re
import shlex
import shutil
import tomllib
from pathlib import Path

import pytest

from rollnip._cli import main

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```(\w*)\n(.*?)```", README, flags=re.S)
#: commands that take minutes: run by the slow test
SLOW = ("rollnip figures",)


def commands() -> list[str]:
    out = []
    for lang, body in BLOCKS:
        if lang:
            continue
        for line in body.splitlines():
            for part in line.split("&&"):
                part = part.split("  #")[0].strip()
                if part.startswith("rollnip "):
                    out.append(part)
    return out


def run_in(directory: Path, command: str, monkeypatch) -> None:
    monkeypatch.chdir(directory)
    args = shlex.split(command)[1:]
    try:
        main(args)
    except SystemExit as exc:
        assert exc.code in (0, None), f"{command!r} exited with {exc.code}"


@pytest.fixture()
def clone(tmp_path: Path) -> Path:
    """A directory with the shipped examples, as in a fresh clone."""
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    return tmp_path


def test_the_readme_names_only_shipped_files():
    for command in commands():
        for word in shlex.split(command):
            if word.startswith("examples/"):
                assert (ROOT / word).exists(), f"{command!r} names a file that is not shipped"


def test_every_readme_command_runs(clone: Path, monkeypatch, capsys):
    pytest.importorskip("jax")
    ran = []
    for command in commands():
        if command.startswith(SLOW) or "--scheduler" in command:
            continue
        run_in(clone, command, monkeypatch)
        ran.append(command)
    capsys.readouterr()
    assert any(c.startswith("rollnip demo") for c in ran)
    assert any(c.startswith("rollnip sweep") for c in ran)
    assert (clone / "rollnip-demo" / "pressure_gap.png").exists()
    assert (clone / "study-sls" / "sweep.nc").exists()
    assert (clone / "nip" / "nip_cover.vtu").exists()


@pytest.mark.slow
def test_the_slow_readme_commands_run(clone: Path, monkeypatch):
    for command in commands():
        if command.startswith(SLOW):
            run_in(clone, command, monkeypatch)


def test_the_readme_python_snippet_runs(tmp_path: Path, monkeypatch):
    pytest.importorskip("jax")
    monkeypatch.chdir(tmp_path)
    for lang, body in BLOCKS:
        if lang == "python":
            exec(compile(body, "README.md", "exec"), {})
    assert (tmp_path / "nip-results" / "result.json").exists()


def test_the_readme_toml_example_is_the_shipped_case():
    shown = [tomllib.loads(body) for lang, body in BLOCKS if lang == "toml"]
    shipped = tomllib.loads((ROOT / "examples" / "case_si.toml").read_text())
    assert shown == [shipped]
