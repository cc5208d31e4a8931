"""The host side as one installed package: the console command and its subcommands, the pinned
dependencies, and no edits of Python's module search path anywhere."""
import pathlib
import re
import subprocess
import sys
import tomllib

import pytest

from dualarm_vdc import cli
from dualarm_vdc.core import paths

ROOT = paths.root()
EXE = pathlib.Path(sys.executable).parent / "dualarm-vdc"


def test_the_package_is_installed_and_found_without_a_search_path():
    """The test process imports the checkout's sources through the editable install, not through a
    variable or a sys.path entry of its own."""
    import dualarm_vdc
    assert pathlib.Path(dualarm_vdc.__file__).resolve().parent == ROOT / "host" / "dualarm_vdc"
    assert EXE.is_file()
    r = subprocess.run([sys.executable, "-c", "import dualarm_vdc, sys; print(dualarm_vdc.__file__)"],
                       cwd="/", capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"})
    assert r.returncode == 0 and r.stdout.strip().startswith(str(ROOT / "host")), r.stderr


def test_the_command_lists_every_subcommand():
    r = subprocess.run([EXE, "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    for name in cli.COMMANDS:
        assert re.search(rf"^  {re.escape(name)} ", r.stdout, re.M), name
    bad = subprocess.run([EXE, "no-such-job"], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown subcommand" in bad.stderr


@pytest.mark.parametrize("name", list(cli.COMMANDS))
def test_each_subcommand_answers_help(name):
    r = subprocess.run([EXE, name, "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"usage: dualarm-vdc {name}"), r.stdout[:200]


def test_run_help_lists_the_dual_panda_options():
    r = subprocess.run([EXE, "run", "--help"], capture_output=True, text=True)
    for opt in ("--scenario", "--set", "--out", "--no-figures", "--progress", "--no-robustness", "--no-crosscheck"):
        assert opt in r.stdout, opt
    bad = subprocess.run([EXE, "run", "--no-crosscheck", "--out", "/nonexistent"], capture_output=True, text=True)
    assert bad.returncode == 2 and "dual-Panda scenario only" in bad.stderr


def test_the_dependencies_are_the_pinned_ones():
    """pyproject.toml's dependencies carry the versions of host/requirements.txt (the .venv's pins)."""
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    pins = dict(line.lower().split("==") for line in (ROOT / "host" / "requirements.txt").read_text().split())
    for d in deps:
        name, ver = d.lower().split("==")
        assert pins.get(name) == ver, d


def test_nothing_edits_the_module_search_path():
    var = "PYTHON" + "PATH"
    edit = re.compile(r"sys\.path\.(insert|append)|sys\.path\s*=|" + var)
    hits = []
    files = [ROOT / "Makefile", ROOT / "README.md"]
    for top in ("tools", "host", "tests"):
        files += [p for p in (ROOT / top).rglob("*") if p.is_file() and "corpus" not in p.parts
                  and "__pycache__" not in p.parts and p.suffix in (".py", ".sh", ".toml", ".md", ".txt", "")]
    for f in files:
        for i, line in enumerate(f.read_text(errors="replace").splitlines(), 1):
            if edit.search(line):
                hits.append(f"{f.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not hits, "\n".join(hits)


def test_every_option_of_every_subcommand_says_what_it_does(monkeypatch):
    """Each subcommand's parser, caught as its main builds it: every option carries a help text."""
    import argparse
    import importlib

    class Built(Exception):
        pass

    parsers = []

    def catch(self, *a, **k):
        parsers.append(self)
        raise Built

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", catch)
    monkeypatch.setattr(argparse.ArgumentParser, "parse_known_args", catch)
    bare = []
    for name, (mod, _) in cli.COMMANDS.items():
        parsers.clear()
        with pytest.raises(Built):
            importlib.import_module(f"dualarm_vdc.{mod}").main([])
        stack = list(parsers)
        while stack:
            p = stack.pop()
            for act in p._actions:
                if isinstance(act, argparse._SubParsersAction):
                    stack += list(act.choices.values())
                elif act.option_strings and not act.help:
                    bare.append(f"{name} {act.option_strings[-1]}")
    assert not bare, bare


def test_the_readme_is_short_and_the_code_says_what_it_does_not_which_issue():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 150
    issue = re.compile(r"issue ?#?[0-9]+", re.I)
    hits = [f"README.md:{i}" for i, line in enumerate(readme.splitlines(), 1) if issue.search(line)]
    for top in ("firmware", "host", "tools"):
        for p in (ROOT / top).rglob("*"):
            if p.is_file() and p.suffix in (".c", ".h", ".cpp", ".hpp", ".py", ".sh", ".def", ".dbc", ".json", ".toml",
                                            ".ld", ".s", ".txt", ".cmake", "") and "__pycache__" not in p.parts:
                for i, line in enumerate(p.read_text(errors="replace").splitlines(), 1):
                    if issue.search(line):
                        hits.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not hits, "\n".join(hits)


def test_one_version_everywhere():
    """The header's VDC_VERSION_STRING is the package's metadata, dualarm_vdc.__version__, what every build
    of the controller library reports, what `dualarm-vdc --version` prints (the CMake package's: make cmake-package); the changelog and the licence exist."""
    from importlib.metadata import version
    import dualarm_vdc
    from dualarm_vdc.core.lib import load
    h = (ROOT / "firmware" / "include" / "vdc" / "vdc_version.h").read_text()
    v = re.search(r'#define VDC_VERSION_STRING "([^"]+)"', h).group(1)
    parts = [int(re.search(rf"#define VDC_VERSION_{k} (\d+)", h).group(1)) for k in ("MAJOR", "MINOR", "PATCH")]
    assert v == ".".join(map(str, parts))
    assert version("dualarm-vdc") == dualarm_vdc.__version__ == v
    for variant in ("f", "d", "f3"):
        assert load(variant).version == v
    r = subprocess.run([EXE, "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == v
    assert (ROOT / "LICENSE").read_text().lstrip().startswith("Apache License")
    assert "Version 2.0, January 2004" in (ROOT / "LICENSE").read_text()
    assert (ROOT / "CHANGELOG.md").is_file() and (ROOT / "NOTICE").is_file()
