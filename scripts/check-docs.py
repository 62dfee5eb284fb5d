#!/usr/bin/env python3
"""Checks that the docs name what exists: links, binaries, subcommands, scripts and flags.

Reads README.md and docs/**/*.md (or the PAGEs given) and prints one line per problem,
`FILE:LINE: what is wrong`, exit 1 if any, else one summary line, exit 0. Exit 2: bad
usage, or a binary the docs name is not built. Each --help is run once.

Checked:
- Relative links and images outside code, `[text](path)`, `[text](path#anchor)`, and
  `[ref]: path` definitions: the path exists, relative to the page (`/path`: to the
  root). An anchor into a .md page (`#a`: the page itself) must be the GitHub slug of
  one of its `#` headings (lowercased, punctuation but - and _ dropped, spaces to -;
  repeats suffixed -1, -2, ...). Links with a scheme (https:, mailto:) are not checked.
- Commands: every line of a fence tagged sh, bash, shell or console (console: its `$ `
  lines), and each inline code span whose first word is a project binary or scripts/...
  Split at && || | ; and line ends (a trailing \\ continues a line); stepped over: `$ `
  prompts, leading VAR=value words (kept for `$VAR` later on the page: B=target/release/
  toast-solver, then `$B solve`), sudo/env/time/nohup/exec/export, python3/bash/sh.
  - A project binary (a `[[bin]]` named toast-* in a member's Cargo.toml; another toast-*
    command word is reported): the words after it that its --help lists under Commands:
    are its subcommands, nested (another word is an error where every usage line wants a
    <COMMAND>); each --flag after them must be declared in that subcommand's --help (a
    line starting `  --flag` or `  -f, --flag`). A binary whose --help fails but prints
    `NAME: error: usage: ...` (toast-records) is checked against any --flag of that text.
  - scripts/NAME as the command word (also $TOAST/scripts/NAME): it exists, and each
    --flag is named somewhere in its --help output (run with TOAST_BIN=the binaries'
    folder), or in that of the script its usage passes `[other.sh options]` to. A script
    without --help in its source is reported, not run. Any other scripts/... word must
    exist, and a command word that is a path into a folder of the checkout (benches/x.py).
Skipped, by rule:
- Fences with no tag or another one (diagrams, slurm.conf, Rust, Python); docs/results/
  (raw outputs of the tools, headed by the commands of their runs as they were then).
- Other tools (cargo, kubectl, sbatch, ...); flags after a bare `--` (those of the
  command a script runs: `dataset.sh ... -- --problem rover`); quoted words (`--sbatch
  "--partition=x"`); comments; short flags; values (`--problem NAME`: --problem only).
  `[--flag]` and `--flag=x` count as --flag; `<its CPUs>` is a placeholder; a|b is no pipe.

Binaries: from --bin DIR, or each from target/debug, else target/release (the release
toast-predictor of scripts/setup.sh has no `train`: prefer target/debug). --self-test
copies README.md into a temporary checkout (the rest linked), breaks a link, an anchor
and a flag in it, and asserts that the check reports those three and exits 1.
"""

import argparse
import bisect
import os
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path
from urllib.parse import unquote

ROOT = Path(__file__).resolve().parent.parent
SHELL_TAGS = {"sh", "bash", "shell", "console"}
PREFIXES = {"sudo", "env", "time", "nohup", "exec", "export"}
INTERPRETERS = {"python3", "python", "bash", "sh"}
REDIRECTS = {">", ">>", "<", ">&", "&>"}
FLAG = re.compile(r"--[A-Za-z0-9][\w-]*")


class Fatal(Exception):
    """What stops the check before it can say anything about the docs (exit 2)."""


def slug(heading):
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)
    text = re.sub(r"<[^>]+>", "", text).strip().lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def words(segments):
    """The shell words of one logical line, (line, text) per physical line, as (word, line)
    pairs, one list per simple command. Quoted words keep their quotes (not flags)."""
    cmds, cur = [], []
    for no, text in segments:
        text = re.sub(r"<\w[^<>]*\w>", "PLACEHOLDER", text.removesuffix("\\"))  # `<its CPUs>`
        text = re.sub(r"(?<=\S)\|(?=\S)", "/", text)  # `--loss mse|lagrangian`: no pipe
        lex = shlex.shlex(text, posix=False, punctuation_chars=";&|<>")
        lex.whitespace_split = True
        try:
            tokens = list(lex)
        except ValueError:  # an unmatched quote: an apostrophe in prose
            tokens = text.split()
        for token in tokens:
            if token in ("&&", "||", "|", "&", ";"):
                cmds, cur = cmds + [cur] if cur else cmds, []
            else:
                cur.append((token, no))
    return cmds + [cur] if cur else cmds


class Checker:
    def __init__(self, root, bindir):
        self.root, self.bindir = root, bindir
        self.problems, self.helps, self.headings = [], {}, {}
        self.stats = dict(pages=0, links=0, commands=0, flags=0)
        self.sites = dict(link=[], anchor=[], flag=[])  # what --self-test breaks
        self.binaries, self.vars = set(), {}
        for manifest in sorted(root.glob("*/Cargo.toml")):
            self.binaries |= set(re.findall(r'\[\[bin\]\]\s*name\s*=\s*"(toast-[\w-]+)"', manifest.read_text()))

    def problem(self, page, line, what):
        self.problems.append((page, line, what))

    def binary(self, name):
        dirs = [self.bindir] if self.bindir else [self.root / "target/debug", self.root / "target/release"]
        for d in dirs:
            if (Path(d) / name).is_file():
                return Path(d) / name
        raise Fatal(f"{name} is not in {' or '.join(map(str, dirs))}: build it (cargo test --workspace) or give --bin DIR")

    def help_of(self, argv, env=None):
        key = tuple(map(str, argv))
        if key not in self.helps:
            try:
                out = subprocess.run([*key, "--help"], capture_output=True, text=True, timeout=60, env=env, cwd=self.root)
                self.helps[key] = (out.returncode, out.stdout + out.stderr)
            except (OSError, subprocess.TimeoutExpired) as e:
                self.helps[key] = (-1, str(e))
        return self.helps[key]

    def headings_of(self, path):
        if path not in self.headings:
            slugs, fence = set(), None
            for line in path.read_text(errors="replace").splitlines():
                fence = fence_of(line, fence)[0]
                m = not fence and re.match(r" {0,3}#{1,6}\s+(.*?)(\s+#+)?\s*$", line)
                if m and (s := slug(m.group(1))):
                    k = 0
                    while (f"{s}-{k}" if k else s) in slugs:
                        k += 1
                    slugs.add(f"{s}-{k}" if k else s)
            self.headings[path] = slugs
        return self.headings[path]

    def page(self, rel):
        path = self.root / rel
        self.stats["pages"] += 1
        lines, fence, prose, block = path.read_text(errors="replace").splitlines(), None, [], None
        for no, line in enumerate(lines, 1):
            fence, tag, edge = fence_of(line, fence)
            prose.append("" if fence or edge else line)
            if edge and fence:  # a fence opens: its lines are kept if it holds shell commands
                block, console = ([] if tag in SHELL_TAGS else None), tag == "console"
            elif edge:
                if block:
                    self.commands(rel, block, fenced=True)
                block = None
            elif block is not None:
                if console and not line.lstrip().startswith("$ ") and not (block and block[-1][1].endswith("\\")):
                    line = ""  # output, not a command
                block.append((no, re.sub(r"^(\s*)\$ ", r"\1  ", line)))
        text = "\n".join(prose)
        starts = [m.start() for m in re.finditer(r"^", text, re.M)]
        spans = list(re.finditer(r"(`+)(?!`)(.+?)(?<!`)\1(?!`)", text, re.S))
        for m in spans:
            span = m.group(2).strip()
            first = span.split(None, 1)[0] if span else ""
            if first.rsplit("/", 1)[-1] in self.binaries or first.startswith("scripts/"):
                line = bisect.bisect_right(starts, m.start(2))
                self.commands(rel, [(line, span.replace("\n", " "))], fenced=False)
        bare = re.sub(r"(`+)(?!`)(.+?)(?<!`)\1(?!`)", lambda m: re.sub(r"[^\n]", " ", m.group(0)), text, flags=re.S)
        inline = r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)"
        for m in re.finditer(rf"{inline}|^ {{0,3}}\[[^\]]+\]:\s*<?([^\s>]+)", bare, re.M):
            self.link(rel, bisect.bisect_right(starts, m.start()), m.group(1) or m.group(2))

    def link(self, rel, line, target):
        if re.match(r"[A-Za-z][\w+.-]*:", target) or target.startswith("//"):
            return
        self.stats["links"] += 1
        path, _, anchor = target.partition("#")
        page = self.root / rel
        dest = page if not path else (self.root / path.lstrip("/") if path.startswith("/") else page.parent / unquote(path))
        if not dest.exists():
            return self.problem(rel, line, f"broken link: {target} ({path} does not exist)")
        if path and not anchor:
            self.sites["link"].append((line, path))
        if anchor and dest.suffix == ".md":
            self.sites["anchor"].append((line, anchor))
            if unquote(anchor).lower() not in self.headings_of(dest.resolve()):
                self.problem(rel, line, f"broken link: {target} (no heading of {dest.name} has the anchor #{anchor})")

    def commands(self, rel, block, fenced):
        logical = []
        for no, line in block:
            if logical and logical[-1][-1][1].endswith("\\"):
                logical[-1].append((no, line))
            else:
                logical.append([(no, line)])
        for segments in logical:
            for cmd in words(segments):
                self.command(rel, cmd, fenced)

    def command(self, rel, cmd, fenced):
        while cmd and (cmd[0][0] in PREFIXES or re.match(r"[A-Za-z_]\w*=", cmd[0][0])):
            word = cmd.pop(0)[0]
            if not cmd and "=" in word:
                name, value = word.split("=", 1)
                self.vars[name] = value
        if cmd and cmd[0][0] in INTERPRETERS:
            cmd.pop(0)
            if cmd and cmd[0][0].startswith("-"):
                return  # python3 -c '...'
        if not cmd:
            return
        (word, line), args = cmd[0], []
        skip = False
        for w, n in cmd[1:]:
            if skip or w in REDIRECTS:
                skip = w in REDIRECTS
                continue
            args.append((w, n))
        word = re.sub(r"\$\{?(\w+)\}?", lambda m: self.vars.get(m.group(1), m.group(0)), word)
        base = word.rsplit("/", 1)[-1]
        for w, n in args:
            if w.startswith("scripts/") and not (self.root / w).exists() and "*" not in w:
                self.problem(rel, n, f"{w} does not exist")
        if base in self.binaries:
            self.check_binary(rel, line, base, args, fenced)
        elif re.fullmatch(r"toast-[a-z-]+", base) and fenced:
            self.problem(rel, line, f"{base} is no binary of the workspace ({', '.join(sorted(self.binaries))})")
        elif m := re.search(r"(?:^|/)(scripts/[\w./-]+)$", word):
            self.check_script(rel, line, m.group(1), args)
        elif "/" in word and word[0] not in "/~$." and (self.root / word.split("/")[0]).is_dir():
            if not (self.root / word).exists() and word.split("/")[0] != "target":
                self.problem(rel, line, f"{word} does not exist")

    def flags(self, args):
        for w, n in args:
            if w == "--":
                return
            if m := FLAG.match(w.lstrip("[(")):
                yield m.group(), n

    def check_binary(self, rel, line, name, args, fenced):
        self.stats["commands"] += 1
        exe, path = self.binary(name), []
        code, text = self.help_of([exe])
        while args and not args[0][0].startswith("-"):
            subs = re.findall(r"^  (\S+)", text.split("\nCommands:\n", 1)[1].split("\n\n", 1)[0], re.M) if "\nCommands:\n" in text else []
            if args[0][0] in subs:
                path.append(args.pop(0)[0])
                code, text = self.help_of([exe, *path])
                continue
            usage = re.search(r"^Usage: (.*(?:\n {7}.*)*)", text, re.M)
            if subs and usage and all("<COMMAND>" in u for u in usage.group(1).split("\n")):
                return self.problem(rel, args[0][1], f"{' '.join([name, *path])} has no subcommand {args[0][0]!r} ({', '.join(subs)})")
            break
        if code != 0 and not re.search(r"^\S+: error: usage: ", text, re.M):
            return self.problem(rel, line, f"`{' '.join([name, *path])} --help` exits {code}: {text.strip()[:100]}")
        declared = set(re.findall(r"^\s+(?:-\w, )?(--[\w-]+)", text, re.M)) if "Usage: " in text else set(FLAG.findall(text))
        declared |= {"--help"}
        for flag, n in self.flags(args):
            self.stats["flags"] += 1
            if fenced:
                self.sites["flag"].append((n, flag))
            if flag not in declared:
                self.problem(rel, n, f"{' '.join([name, *path])} has no flag {flag}")

    def script_help(self, path):
        env = dict(os.environ, TOAST_BIN=str(self.bindir or self.binary("toast-solver").parent))
        return self.help_of([sys.executable, path] if path.suffix == ".py" else [path], env)

    def check_script(self, rel, line, script, args):
        path = self.root / script
        if not path.exists():
            return self.problem(rel, line, f"{script} does not exist")
        if path.is_dir():
            return
        self.stats["commands"] += 1
        flags = list(self.flags(args))
        if not flags:
            return
        source = path.read_text(errors="replace")
        if "--help" not in source and "argparse" not in source:
            return self.problem(rel, line, f"{script} has no --help to check {flags[0][0]} against")
        code, text = self.script_help(path)
        if code != 0:
            return self.problem(rel, line, f"`{script} --help` exits {code}: {text.strip()[:100]}")
        declared = set(FLAG.findall(text)) | {"--help"}
        for other in re.findall(r"\[(\S+\.sh) options\]", text):  # options it passes on
            declared |= set(FLAG.findall(self.script_help(path.parent / other)[1]))
        for flag, n in flags:
            self.stats["flags"] += 1
            if flag not in declared:
                self.problem(rel, n, f"{script} has no flag {flag} (its --help does not name it)")


def fence_of(line, fence):
    """(the open fence after this line or None, its tag, whether this line is a fence)."""
    m = re.match(r" {0,3}(`{3,}|~{3,})\s*([^`\s]*)", line)
    if not m:
        return fence, None, False
    if fence is None:
        return m.group(1), m.group(2).lower(), True
    if m.group(1)[0] == fence[0] and len(m.group(1)) >= len(fence) and not m.group(2):
        return None, None, True
    return fence, None, False


def pages_of(root):
    docs = sorted(p for p in (root / "docs").rglob("*.md") if p.relative_to(root / "docs").parts[0] != "results")
    return ["README.md"] + [str(p.relative_to(root)) for p in docs]


def check(root, bindir, pages):
    checker = Checker(root, bindir)
    for rel in pages:
        checker.vars = {}
        checker.page(rel)
    checker.problems.sort(key=lambda p: (pages.index(p[0]), p[1]))
    return checker


def self_test(bindir):
    """Breaks a link, an anchor and a flag of a copy of README.md; the check must report them."""
    good = check(ROOT, bindir, ["README.md"])
    if good.problems:
        return ["self-test: README.md itself fails the check; fix it first"]
    (link, path), (anchor_line, anchor), (flag_line, flag) = (good.sites[k][0] for k in ("link", "anchor", "flag"))
    lines = (ROOT / "README.md").read_text().split("\n")
    lines[link - 1] = lines[link - 1].replace(f"]({path})", f"]({path}.missing)", 1)
    lines[anchor_line - 1] = lines[anchor_line - 1].replace(f"#{anchor})", f"#{anchor}-renamed)", 1)
    lines[flag_line - 1] = re.sub(rf"{flag}(?![\w-])", f"{flag}-renamed", lines[flag_line - 1], count=1)
    expected = [f"README.md:{link}: broken link: {path}.missing", f"README.md:{anchor_line}: broken link: ",
                f"README.md:{flag_line}: ", f"has no flag {flag}-renamed"]
    with tempfile.TemporaryDirectory() as tmp:
        for entry in ROOT.iterdir():
            if entry.name != "README.md":
                os.symlink(entry, Path(tmp) / entry.name)
        (Path(tmp) / "README.md").write_text("\n".join(lines))
        argv = [sys.executable, __file__, "--root", tmp, "README.md"] + (["--bin", str(bindir)] if bindir else [])
        out = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    failures = [] if out.returncode == 1 else [f"self-test: the broken copy exits {out.returncode}, not 1"]
    failures += [f"self-test: the check did not report {e!r}" for e in expected if e not in out.stdout]
    if len(out.stdout.splitlines()) != 3:
        failures.append(f"self-test: 3 problems expected, reported:\n{out.stdout}{out.stderr}")
    return failures


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("pages", nargs="*", metavar="PAGE", help="pages to check, relative to the root (default README.md and docs/**/*.md but docs/results/)")
    ap.add_argument("--bin", type=Path, metavar="DIR", help="folder of the binaries (default each from target/debug, else target/release)")
    ap.add_argument("--root", type=Path, default=ROOT, metavar="DIR", help="the checkout to check (default this script's)")
    ap.add_argument("--self-test", action="store_true", help="show that the check fails on a broken link, anchor and flag")
    args = ap.parse_args()
    if args.bin and not args.bin.is_dir():
        ap.error(f"--bin {args.bin}: no such folder")
    root = args.root.resolve()
    bindir = args.bin.resolve() if args.bin else None
    try:
        if args.self_test:
            failures = self_test(bindir)
            print("\n".join(failures) or "check-docs: self-test: a broken link, anchor and flag are reported, exit 1")
            return 1 if failures else 0
        pages = args.pages or pages_of(root)
        for rel in pages:
            if not (root / rel).is_file():
                ap.error(f"{rel}: no such page under {root}")
        checker = check(root, bindir, pages)
    except Fatal as e:
        print(f"check-docs: error: {e}", file=sys.stderr)
        return 2
    for page, line, what in checker.problems:
        print(f"{page}:{line}: {what}")
    if checker.problems:
        return 1
    s = checker.stats
    print(f"check-docs: {s['pages']} pages, {s['links']} links, {s['commands']} commands, {s['flags']} flags checked: no problems")
    return 0


if __name__ == "__main__":
    sys.exit(main())
