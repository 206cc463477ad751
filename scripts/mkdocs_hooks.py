"""MkDocs hook: the command-line reference is the CLI's own --help, run at build time.

A line ``<!-- help: COMMAND -->`` in a page becomes a text block with ``ctrforce COMMAND --help``
(``<!-- help: -->`` the top-level help). The built CLI is ``$CTRFORCE_CLI`` (default the Release
tree's build/test/ctrforce, else ``ctrforce`` on PATH). The page that holds the reference must
cover every subcommand that ``ctrforce --help`` lists: a new command cannot go undocumented.
"""

import os
import re
import shutil
import subprocess
from pathlib import Path

from mkdocs.exceptions import PluginError

ROOT = Path(__file__).resolve().parents[1]
MARK = re.compile(r"^<!-- help: ?([a-z]*) -->$", re.M)


def _cli():
    given = os.environ.get("CTRFORCE_CLI")
    if given:
        return given
    built = ROOT / "build" / "test" / "ctrforce"
    if built.exists():
        return str(built)
    found = shutil.which("ctrforce")
    if not found:
        raise PluginError("docs: no ctrforce CLI (set CTRFORCE_CLI or build build/test)")
    return found


def _help(command):
    cli = _cli()
    argv = [cli, command, "--help"] if command else [cli, "--help"]
    env = dict(os.environ, COLUMNS="100")
    done = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=120)
    if done.returncode != 0:
        raise PluginError(f"docs: `ctrforce {command} --help` failed: {done.stderr.strip()}")
    text = done.stdout.replace(cli, "ctrforce")
    return "```text\n" + text.rstrip() + "\n```"


def _subcommands():
    text = _help("")
    listed = text.split("Subcommands:", 1)[1] if "Subcommands:" in text else ""
    return {m.group(1) for m in re.finditer(r"^  ([a-z]+) ", listed, re.M)}


def on_page_markdown(markdown, page, config, files):
    marks = MARK.findall(markdown)
    if not marks:
        return markdown
    missing = _subcommands() - set(marks)
    if missing:
        raise PluginError(f"docs: {page.file.src_path} lacks the help of: {', '.join(sorted(missing))}")
    return MARK.sub(lambda m: _help(m.group(1)), markdown)
