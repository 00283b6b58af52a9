#!/usr/bin/env python3
"""Checks the documentation against the tree and the binary it describes.

1. Every relative link in README.md, CONTRIBUTING.md, CHANGELOG.md and docs/*.md
   names a file or folder that exists (anchors are not checked).
2. Every `ibr ...` command line in a fenced code block parses: its subcommands
   exist and each --flag it uses is one that `ibr SUBCOMMAND --help` lists.
3. README.md has at most 250 lines.
4. No code comment carries a date or a tuning round: comments state contracts,
   figures belong in docs/benchmarks.md.

Usage: docs_check.py SOURCE_DIR IBR_BINARY
"""
import pathlib
import re
import shlex
import subprocess
import sys

README_MAX_LINES = 250
LINK = re.compile(r'\[[^\]]*\]\(([^)\s]+)\)')
FENCE = re.compile(r'^\s*```')
# An option in CLI11's help: its names, then a value's type where it takes one.
OPTION = re.compile(r'^\s{2}((?:-[A-Za-z],)?--[\w-]+)( [A-Z]+)?', re.MULTILINE)
DATED_COMMENT = re.compile(
    r'(//|^\s*#).*(\b20\d\d-\d\d-\d\d\b|\b(first|second|third|fourth|fifth|sixth) round\b)',
    re.IGNORECASE)


def doc_files(src):
    files = [src / name for name in ('README.md', 'CONTRIBUTING.md', 'CHANGELOG.md')]
    files += sorted((src / 'docs').glob('**/*.md'))
    return [f for f in files if f.exists()]


def check_links(src, doc):
    errors = []
    for number, line in enumerate(doc.read_text().split('\n'), 1):
        for target in LINK.findall(line):
            if re.match(r'^[a-z][a-z0-9+.-]*:', target) or target.startswith('#'):
                continue  # a URL or an anchor in the same file
            path = target.split('#', 1)[0]
            resolved = (doc.parent / path).resolve()
            if not resolved.exists():
                errors.append(f'{doc.relative_to(src)}:{number}: link to {target}: no such file')
            elif src.resolve() not in resolved.parents and resolved != src.resolve():
                errors.append(f'{doc.relative_to(src)}:{number}: link to {target} leaves the repository')
    return errors


def command_lines(doc):
    """(line number, command) of each `ibr` command in the file's fenced blocks;
    a line ending in a backslash continues on the next."""
    in_block, pending, start = False, '', 0
    for number, line in enumerate(doc.read_text().split('\n'), 1):
        if FENCE.match(line):
            in_block, pending = not in_block, ''
            continue
        if not in_block:
            continue
        if not pending:
            start = number
        pending += line.rstrip('\\').rstrip() + ' '
        if line.rstrip().endswith('\\'):
            continue
        text, pending = pending, ''
        text = re.sub(r'\s#\s.*$', '', text)  # a shell comment
        for part in re.split(r'&&|\|\||;|\|', text):
            words = part.split()
            while words and ('=' in words[0] or words[0] in ('$', 'sudo', 'time')):
                words = words[1:]  # VAR=value prefixes, prompts
            if words and re.fullmatch(r'(\S*/)?ibrd?', words[0]):
                yield start, ' '.join(words)


class Cli:
    def __init__(self, binary):
        self.binary = binary
        self.helps = {}

    def help(self, path):
        key = tuple(path)
        if key not in self.helps:
            run = subprocess.run([self.binary, *path, '--help'], capture_output=True, text=True,
                                 timeout=30)
            self.helps[key] = run.stdout + run.stderr if run.returncode == 0 else None
        return self.helps[key]

    def subcommands(self, path):
        text = self.help(path) or ''
        section = text.split('Subcommands:', 1)
        if len(section) < 2:
            return set()
        return {m.group(1) for m in re.finditer(r'^\s{2}(\S+)', section[1], re.MULTILINE)}

    def options(self, path):
        """The options of `path` and of the commands above it (a global option may come
        anywhere): each long and short name, and whether it takes a value."""
        known = {}
        for depth in range(len(path) + 1):
            options = (self.help(path[:depth]) or '').split('Subcommands:', 1)[0]
            for m in OPTION.finditer(options):
                for name in m.group(1).split(','):
                    known[name] = bool(m.group(2))
        return known

    def check(self, command):
        try:
            words = shlex.split(command)[1:]
        except ValueError as error:
            return f'cannot split: {error}'
        path, skip_value = [], False
        for word in words:
            if skip_value:
                skip_value = False
                continue
            if word.startswith('--'):
                name = word.split('=', 1)[0]
                known = self.options(path)
                if name not in known:
                    return f"'ibr {' '.join(path)}' has no option {name}"
                skip_value = known[name] and '=' not in word
            elif re.fullmatch(r'-[A-Za-z]+', word):
                known = self.options(path)
                for letter in word[1:]:
                    if '-' + letter not in known:
                        return f"'ibr {' '.join(path)}' has no option -{letter}"
            elif word in self.subcommands(path):
                path.append(word)
                if self.help(path) is None:
                    return f"'ibr {' '.join(path)} --help' fails"
            elif not path:
                return f'no command {word!r}'
        return None


def check_comments(src):
    errors = []
    sources = [p for p in src.rglob('*') if p.is_file() and not any(
        part.startswith('build') or part == '.git' for part in p.relative_to(src).parts)]
    for path in sources:
        if path.suffix not in ('.h', '.cc', '.inc', '.sh', '.py', '.proto') and \
                path.name not in ('CMakeLists.txt', 'Makefile', 'Dockerfile'):
            continue
        for number, line in enumerate(path.read_text(errors='replace').split('\n'), 1):
            if DATED_COMMENT.search(line):
                errors.append(f'{path.relative_to(src)}:{number}: a comment with a date or a round')
    return errors


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    src, cli = pathlib.Path(sys.argv[1]), Cli(sys.argv[2])
    errors, commands = [], 0
    docs = doc_files(src)
    for doc in docs:
        errors += check_links(src, doc)
        for number, command in command_lines(doc):
            commands += 1
            problem = cli.check(command)
            if problem:
                errors.append(f'{doc.relative_to(src)}:{number}: {command}: {problem}')
    readme_lines = len((src / 'README.md').read_text().split('\n')) - 1
    if readme_lines > README_MAX_LINES:
        errors.append(f'README.md: {readme_lines} lines, more than {README_MAX_LINES}')
    errors += check_comments(src)
    for error in errors:
        print(f'docs: {error}')
    if errors:
        sys.exit(f'docs: {len(errors)} problem(s)')
    print(f'docs: {len(docs)} files: every link resolves, all {commands} ibr command lines parse')


if __name__ == '__main__':
    main()
