"""The docs run as written. Every code block of README.md and of the site (docs/**/*.md), page by
page, in order, in a fresh folder that holds the shipped robots/, scenarios/ and studies/:

- ```console blocks: each `$ ` command runs (a trailing `\\` continues it); the output lines shown
  under it must appear in what it printed, numbers aside (same words, same layout). `... &` runs
  in the background until the block ends.
- ```bash blocks: each line is a command.
- ```python blocks: executed in one namespace per page.
- ```toml blocks: parsed; a robot, scenario, tracker or study spec is checked by its loader; a
  block whose first line is `# NAME.toml...` is written to NAME.toml for the blocks after it.
- ```xml blocks: well-formed.
- a block included from a file (`--8<--`, the C++ consumer the CMake test builds): the file exists.

A block is not run only when the line before it says why: `<!-- docs: skip REASON -->`.
`<!-- docs: until FILE has N lines -->` runs the block's last command until FILE has N lines, then
stops it with SIGINT (exit 130 expected): a long-running command such as `ctrforce live`.
The site itself builds with `mkdocs build --strict` (every warning an error: broken links and
anchors, a missing page, a docstring the API reference cannot read)."""

import os
import re
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import ctrforce
import ctrforce.study

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

ROOT = Path(os.environ.get("CTRFORCE_SOURCE_DIR", Path(__file__).resolve().parents[2]))
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
FENCE = re.compile(r"^(?P<indent> *)```(?P<lang>[a-z]*)\n(?P<body>.*?)^(?P=indent)```$", re.M | re.S)
NOTE = re.compile(r"<!-- docs: (?P<what>skip|until) ?(?P<rest>.*?) -->\s*$")
NUMBER = re.compile(r"[-+]?\d[\d.]*(e[-+]?\d+)?")
HANG_GUARD_S = 600  # only a hang fails on time


def blocks(page):
    """(language, body, note, line) per fenced block; note is the `<!-- docs: ... -->` before it."""
    text = page.read_text()
    found = []
    for m in FENCE.finditer(text):
        before = text[: m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        note = NOTE.search(before)
        body = "\n".join(ln[len(m["indent"]) :] for ln in m["body"].splitlines())
        found.append((m["lang"], body, note, text.count("\n", 0, m.start()) + 1))
    return found


def skeleton(line):
    """A printed line without its numbers and spacing: what a shown output line must match."""
    return " ".join(NUMBER.sub("#", line).split())


def commands(body):
    """[(command, shown output lines)] of a console block."""
    out, cmd = [], None
    for line in body.splitlines():
        if line.startswith("$ "):
            cmd = [line[2:]]
            out.append((cmd, []))
        elif cmd is not None and cmd[-1].endswith("\\"):
            cmd.append(line)
        elif out:
            out[-1][1].append(line)
    return [(" ".join(c.rstrip("\\").strip() for c in cmd), shown) for cmd, shown in out]


def environment():
    cli = os.environ.get("CTRFORCE_CLI")
    path = [str(Path(sys.executable).parent), os.environ["PATH"]]
    if cli:
        path.insert(0, str(Path(cli).resolve().parent))
    return dict(os.environ, PATH=os.pathsep.join(path), MPLBACKEND="Agg", COLUMNS="100")


def wait_for_lines(path, count, proc, where):
    start = time.monotonic()
    while not (path.exists() and path.read_text().count("\n") >= count):
        if proc.poll() is not None:
            pytest.fail(f"{where}: stopped (exit {proc.returncode}) before {path.name} had {count} lines")
        if time.monotonic() - start > HANG_GUARD_S:
            pytest.fail(f"{where}: {path.name} never reached {count} lines")
        time.sleep(0.1)


def run_command(cmd, shown, work, where, until=None):
    """Run one command; check its exit status and the output lines the page shows."""
    if cmd.startswith("source "):  # activating the venv: the test's PATH has it already
        return
    if until is not None:
        # exec: the command is the process signalled, as in a terminal, not a shell around it
        proc = subprocess.Popen(
            "exec " + cmd,
            shell=True,
            cwd=work,
            env=environment(),
            text=True,
            start_new_session=True,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
        )
        wait_for_lines(work / until[0], until[1], proc, where)
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: to the command's process group, as a terminal does
        printed, _ = proc.communicate(timeout=HANG_GUARD_S)
        assert proc.returncode == 130, f"{where}: `{cmd}` exited {proc.returncode} on SIGINT:\n{printed}"
    else:
        done = subprocess.run(
            cmd, shell=True, cwd=work, env=environment(), text=True, capture_output=True, timeout=HANG_GUARD_S
        )
        printed = done.stdout + done.stderr
        assert done.returncode == 0, f"{where}: `{cmd}` exited {done.returncode}:\n{printed}"
    got = {skeleton(ln) for ln in printed.splitlines()}
    for line in shown:
        if line.strip() in ("", "...") or sum(c.isalpha() for c in line) < 8:
            continue
        assert skeleton(line) in got, f"{where}: `{cmd}` did not print\n  {line}\nIt printed:\n{printed}"


def run_shell(body, work, where, note):
    """A console or bash block: its commands in order, `... &` in the background."""
    background = []
    steps = (
        commands(body)
        if body.lstrip().startswith("$")
        else [(ln, []) for ln in body.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    )
    until = None
    if note and note["what"] == "until":
        m = re.fullmatch(r"(\S+) has (\d+) lines", note["rest"])
        assert m, f"{where}: `until` wants 'FILE has N lines'"
        until = (m[1], int(m[2]))
    try:
        for k, (cmd, shown) in enumerate(steps):
            if cmd.rstrip().endswith("&") and not cmd.rstrip().endswith("&&"):
                background.append(
                    subprocess.Popen(
                        cmd.rstrip().rstrip("&"),
                        shell=True,
                        cwd=work,
                        env=environment(),
                        start_new_session=True,
                        stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL,
                    )
                )
                continue
            run_command(cmd, shown, work, where, until if k == len(steps) - 1 else None)
    finally:
        for proc in background:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=HANG_GUARD_S)


def check_toml(body, work, where):
    doc = tomllib.loads(body)
    first = body.splitlines()[0] if body else ""
    named = re.match(r"# (\S+\.toml)\b", first)
    if named:
        (work / named[1]).write_text(body)
    if "tube" in doc:
        ctrforce.parse_robot_toml(body)
    elif "path" in doc:
        ctrforce.parse_scenario_toml(body)
    elif "registration" in doc or "units" in doc:
        ctrforce.parse_tracker_toml(body)
    elif "kind" in doc:
        ctrforce.study.parse_spec(body, where, ROOT / "studies")


def run_block(lang, body, note, work, where, namespace):
    if note and note["what"] == "skip":
        assert note["rest"].strip(), f"{where}: a skipped block needs its reason"
        return
    if body.startswith("--8<--"):
        included = re.match(r'--8<-- "(.+)"', body)[1]
        assert (ROOT / included).is_file(), f"{where}: includes a missing {included}"
    elif lang in ("console", "bash"):
        run_shell(body, work, where, note)
    elif lang == "python":
        exec(compile(body, where, "exec"), namespace)
    elif lang == "toml":
        check_toml(body, work, where)
    elif lang == "xml":
        ET.fromstring(f"<root>{body}</root>")
    elif lang != "text":
        pytest.fail(f"{where}: a ```{lang} block can be neither run nor checked; say why with <!-- docs: skip ... -->")


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_every_code_block_runs(page, tmp_path, monkeypatch):
    for data in ("robots", "scenarios", "studies"):
        (tmp_path / data).symlink_to(ROOT / data)
    monkeypatch.chdir(tmp_path)
    namespace = {}
    for lang, body, note, line in blocks(page):
        run_block(lang, body, note, tmp_path, f"{page.relative_to(ROOT)}:{line}", namespace)


def test_the_site_builds_without_a_warning(tmp_path):
    site = tmp_path / "site"
    # the API reference reads the stubs of the ctrforce under test
    env = dict(
        environment(), CTRFORCE_PYTHON_DIR=str(Path(ctrforce.__file__).resolve().parents[1]), NO_MKDOCS_2_WARNING="1"
    )  # Material's banner about its successor, not about these docs
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
        timeout=HANG_GUARD_S,
    )
    assert done.returncode == 0, done.stderr
    assert not re.search(r"^(WARNING|ERROR)", done.stderr, re.M), done.stderr
    cli_page = (site / "reference" / "cli.html").read_text()
    for command in ("shape", "estimate", "simulate", "demo", "calibrate", "sweep", "live", "replay", "view", "study"):
        assert f"ctrforce {command} " in cli_page, f"the CLI reference lacks the help of {command}"
    api = (site / "reference" / "python.html").read_text()
    assert "force_covariance" in api and "CosseratSolver" in api, "the Python API reference is empty"


def test_readme_links_resolve():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200, "README.md is for a screen or two: the rest goes into docs/"
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
        if not re.match(r"[a-z]+://", target):
            assert (ROOT / target).exists(), f"README.md links to a missing {target}"
