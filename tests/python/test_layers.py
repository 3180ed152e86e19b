"""Layering rules the compiler cannot see. The runtime names its parameters by its own names
("precision", "emotion") and never by a CLI flag: a C host or a Python caller has no --precision.
Each front end words the runtime's ArgumentError itself (apps/motus/flag_names.cpp for the CLI)."""
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")


def string_literals(code):
    """(line, text) of each string literal in C++ source, comments skipped."""
    out, i, line, n = [], 0, 1, len(code)
    while i < n:
        c = code[i]
        if c == "\n":
            line += 1
        if code.startswith("//", i):
            i = code.find("\n", i)
            i = n if i < 0 else i
            continue
        if code.startswith("/*", i):
            j = code.find("*/", i + 2)
            j = n if j < 0 else j + 2
            line += code.count("\n", i, j)
            i = j
            continue
        m = re.match(r'R"([^(]*)\(', code[i:i + 20])
        if m and (i == 0 or not (code[i - 1].isalnum() or code[i - 1] == "_")):
            end = code.find(")" + m.group(1) + '"', i)
            out.append((line, code[i + len(m.group(0)):end]))
            line += code.count("\n", i, end)
            i = end + len(m.group(1)) + 2
            continue
        if c in "\"'":
            j = i + 1
            while j < n and code[j] != c:
                j += 2 if code[j] == "\\" else 1
            if c == '"':
                out.append((line, code[i + 1:j]))
            i = j + 1
            continue
        i += 1
    return out


def flag_literals(code):
    return [(ln, s) for ln, s in string_literals(code) if FLAG.search(s)]


def test_the_scanner_finds_a_flag_in_a_literal_and_nothing_in_comments_or_code():
    code = '''// --comment-flag is fine
    /* so is --this */ int i = 3; --i; while (--depth > 0) {}
    char q = '"'; throw X("--precision bf16", "x");
    auto s = "a--b is no flag"; auto r = R"(use --live-window)";
    '''
    found = flag_literals(code)
    assert [s for _, s in found] == ["--precision bf16", "use --live-window"]
    assert found[0][0] == 3


def test_no_runtime_string_literal_names_a_cli_flag():
    bad = []
    for p in sorted((ROOT / "runtime").rglob("*")):
        if p.suffix in (".cpp", ".h", ".c"):
            for ln, s in flag_literals(p.read_text(errors="replace")):
                bad.append(f"{p.relative_to(ROOT)}:{ln}: \"{s}\"")
    assert not bad, ("the runtime names CLI flags (throw ArgumentError with the parameter's own name; "
                     "the CLI words it, apps/motus/flag_names.cpp):\n" + "\n".join(bad))
