#!/usr/bin/python3
"""Lists the longest function bodies of C++ sources: lines from the line of the opening brace's
signature to the closing brace, both included (comments and blank lines inside count).
Usage: scripts/long_functions.py [-n N] [--max L] DIR...   (default: the loop libraries, 10 rows)
--max L: exit 1 when any function is longer than L lines (the rule of docs/architecture.md: 80).
A brace-matching scan, not a parser: strings, characters and comments are skipped; a block counts as a
function when the text before its brace ends in ')' (or ') const', 'override', 'noexcept', an
initialiser list) and is not a control statement, a lambda inside a function, or a type."""
import os
import re
import sys

CONTROL = re.compile(r'\b(if|for|while|switch|catch|do|else)\s*(\(.*\))?\s*$')
TYPE = re.compile(r'\b(namespace|class|struct|union|enum)\b[^()]*$')


def strip(text):
    """Text with comments, strings and character literals blanked (newlines kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith('//', i):
            j = text.find('\n', i)
            j = n if j < 0 else j
            out.append(' ' * (j - i)); i = j
        elif text.startswith('/*', i):
            j = text.find('*/', i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r'[^\n]', ' ', text[i:j])); i = j
        elif c in '"\'':
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == '\\' else 1
            out.append(c + ' ' * (j - i - 1) + c); i = j + 1
        else:
            out.append(c); i += 1
    return ''.join(out)


def functions(path):
    text = strip(open(path, encoding='utf-8', errors='replace').read())
    stack = []  # (kind, start_line, name)
    last = 0    # index after the last ';', '{' or '}'
    line = 1
    found = []
    for i, c in enumerate(text):
        if c == '\n':
            line += 1
        elif c == '{':
            head = ' '.join(text[last:i].split())
            in_function = any(k == 'fn' for k, _, _ in stack)
            kind = 'block'
            if not in_function and not TYPE.search(head) and not CONTROL.search(head) and \
                    re.search(r'\)\s*(const|override|final|noexcept|\s)*$|\)\s*:.*$', head) and '=' not in head.split('(')[0]:
                kind = 'fn'
            m = re.search(r'([A-Za-z_][\w:~<>]*)\s*\(', head)
            start = line - text[last:i].strip('\n ').count('\n') if kind == 'fn' else line
            stack.append((kind, start, m.group(1) if m else head[:40]))
            last = i + 1
        elif c == '}':
            if stack:
                kind, start, name = stack.pop()
                if kind == 'fn':
                    found.append((line - start + 1, path, start, name))
            last = i + 1
        elif c == ';':
            last = i + 1
    return found


def main(argv):
    n, limit, dirs = 10, None, []
    it = iter(argv)
    for a in it:
        if a == '-n': n = int(next(it))
        elif a == '--max': limit = int(next(it))
        else: dirs.append(a)
    dirs = dirs or ['firmware', 'safety', 'corrections', 'hal']
    rows = []
    for d in dirs:
        for root, _, files in os.walk(d):
            for f in sorted(files):
                if f.endswith(('.cpp', '.hpp')):
                    rows += functions(os.path.join(root, f))
    rows.sort(key=lambda r: -r[0])
    for length, path, start, name in rows[:n]:
        print(f'{length:4d}  {path}:{start}  {name}')
    if limit is not None:
        over = [r for r in rows if r[0] > limit]
        if over:
            print(f'{len(over)} function(s) over {limit} lines', file=sys.stderr)
            return 1
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
