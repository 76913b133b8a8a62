#!/usr/bin/env python3
"""The loop code's number text goes through textio/number.hpp (docs/mcu.md, "Number text").

Usage: check_number_text.py [--nano] PATH...   (folders are searched for *.cpp and *.hpp)

Refuses, naming FILE:LINE, the C library's number routines that allocate on newlib (_Balloc) or that
newlib-nano leaves out without a word:
  - strtod, strtof, strtold, atof and the scanf family (textio::parseDouble / parseDoublePrefix instead);
  - a printf-family call (printf, fprintf, snprintf, sprintf) whose format has a floating conversion
    (%f %e %g %a in any case, with any flags, width, precision) (textio::format / textio::print instead);
  - the v*printf forms and a printf-family call with no literal format, whose conversions the check
    cannot see (textio::vformat / vprint / format instead).
Integer, character and string conversions may stay with the C library. With --nano (the sources of the
newlib-nano MCU image) also a printf-family call with a length newlib-nano's printf does not have
(ll, j, z, t, L, hh, or a PRI..64/MAX/PTR macro): it would print the letters instead of the number.
Exit 1 when any is found, 2 on a bad argument.
"""
import os
import re
import sys

BANNED = re.compile(r"\b(?:std::)?(strtod|strtof|strtold|atof|sscanf|vsscanf|fscanf|vfscanf|scanf|vscanf)\s*\(")
VFORMS = re.compile(r"\b(?:std::)?(vsnprintf|vsprintf|vfprintf|vprintf)\s*\(")
CALL = re.compile(r"(?<![\w:.>])(?:std::|::)?(printf|fprintf|snprintf|sprintf)\s*\(")
NANO_LENGTH = re.compile(r"%[-+ #0]*(?:\*|[0-9]+)?(?:\.(?:\*|[0-9]*))?(?:ll|hh|[jztL])[a-zA-Z]")
NANO_MACRO = re.compile(r"\bPRI[a-zX]*(?:64|MAX|PTR)\b")
FLOAT_CONV = re.compile(r"%[-+ #0]*(?:\*|[0-9]+)?(?:\.(?:\*|[0-9]*))?[lL]?[fFeEgGaA]")


def strip_comments(text):
    """The text with comments blanked (newlines kept, so lines still count) and literals kept."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(text[i:j + 1])
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def call_literals(text, start):
    """The string literals of the call whose '(' is at text[start - 1], joined (adjacent ones concatenate)."""
    depth, i, n, lits = 1, start, len(text), []
    while i < n and depth > 0:
        c = text[i]
        if c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            if c == '"':
                lits.append(text[i + 1:j])
            i = j + 1
            continue
        if c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
        i += 1
    return "".join(lits) if lits else None


def call_text(text, start):
    """The argument text of the call whose '(' is at text[start - 1]."""
    depth, i, n = 1, start, len(text)
    while i < n and depth > 0:
        if text[i] in "\"'":
            q, i = text[i], i + 1
            while i < n and text[i] != q:
                i += 2 if text[i] == "\\" else 1
        elif text[i] == "(":
            depth += 1
        elif text[i] == ")":
            depth -= 1
        i += 1
    return text[start:i]


def check_file(path, nano=False):
    try:
        text = strip_comments(open(path, encoding="utf-8", errors="replace").read())
    except OSError as e:
        return [f"{path}:1: cannot read: {e.strerror}"]
    found = []
    line_of = lambda pos: text.count("\n", 0, pos) + 1
    for m in BANNED.finditer(text):
        found.append(f"{path}:{line_of(m.start())}: {m.group(1)}: allocates on newlib; use textio::parseDouble")
    for m in VFORMS.finditer(text):
        found.append(f"{path}:{line_of(m.start())}: {m.group(1)}: a format the check cannot see; use textio::vformat")
    for m in CALL.finditer(text):
        lits = call_literals(text, m.end())
        if lits is None:
            found.append(f"{path}:{line_of(m.start())}: {m.group(1)} with a format the check cannot see: use textio::format/print")
            continue
        conv = FLOAT_CONV.search(lits.replace("%%", ""))
        if conv:
            found.append(f"{path}:{line_of(m.start())}: {m.group(1)} with '{conv.group(0)}': use textio::format/print")
        elif nano:
            bad = NANO_LENGTH.search(lits.replace("%%", "")) or NANO_MACRO.search(call_text(text, m.end()))
            if bad:
                found.append(f"{path}:{line_of(m.start())}: {m.group(1)} with '{bad.group(0)}', which newlib-nano's "
                             "printf does not have: use textio::format/print")
    return found


def main(argv):
    if len(argv) < 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    nano = len(argv) > 1 and argv[1] == "--nano"
    paths = argv[2:] if nano else argv[1:]
    if not paths:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    files = []
    for p in paths:
        if os.path.isdir(p):
            for root, _, names in os.walk(p):
                files += [os.path.join(root, f) for f in sorted(names) if f.endswith((".cpp", ".hpp"))]
        elif os.path.isfile(p):
            files.append(p)
        else:
            print(f"{p}: no such file or folder", file=sys.stderr)
            return 2
    found = [f for path in sorted(set(files)) for f in check_file(path, nano)]
    for f in found:
        print(f)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
