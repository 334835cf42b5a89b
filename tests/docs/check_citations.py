#!/usr/bin/env python3
"""Every section a file cites in docs/ exists, and no file points outside the
repository for its mathematics.

Scans the source, test, example, client and documentation files for
"docs/<name>.md §N" and checks that docs/<name>.md has a heading "## N.".
A citation of the specification the repository does not hold ("MATH.md")
is an error too. With --self-test, runs the check on a small tree with one
good and two bad citations and expects exactly the two to be reported.
"""
import pathlib
import re
import sys
import tempfile

SCANNED = ("core", "api", "server", "clients", "tests", "examples", "bench", "docs", "scripts")
SUFFIXES = {".cpp", ".hpp", ".h", ".py", ".js", ".html", ".md", ".json", ".sh", ".txt", ".css"}
CITATION = re.compile(r"docs/([a-z_]+)\.md §(\d+)")
OUTSIDE = re.compile(r"\bMATH\.md\b")


def sections(doc):
    return {int(m.group(1)) for m in re.finditer(r"^## (\d+)\.", doc.read_text(), re.M)}


def scanned_files(root):
    yield from (p for p in [root / "README.md"] if p.exists())
    for top in SCANNED:
        base = root / top
        if base.is_dir():
            yield from (p for p in base.rglob("*")
                        if p.is_file() and p.suffix in SUFFIXES and "node_modules" not in p.parts)


def problems(root):
    found = []
    known = {}
    for path in scanned_files(root):
        if path.name == pathlib.Path(__file__).name:
            continue
        text = path.read_text(errors="replace")
        for number, line in enumerate(text.splitlines(), 1):
            where = f"{path.relative_to(root)}:{number}"
            if OUTSIDE.search(line):
                found.append(f"{where}: cites MATH.md, which the repository does not hold")
            for name, section in CITATION.findall(line):
                doc = root / "docs" / f"{name}.md"
                if name not in known:
                    known[name] = sections(doc) if doc.exists() else None
                if known[name] is None:
                    found.append(f"{where}: docs/{name}.md does not exist")
                elif int(section) not in known[name]:
                    found.append(f"{where}: docs/{name}.md has no section {section}")
    return found


def self_test():
    with tempfile.TemporaryDirectory() as tmp:
        root = pathlib.Path(tmp)
        (root / "docs").mkdir()
        (root / "core").mkdir()
        (root / "docs" / "mathematics.md").write_text("# M\n\n## 1. One\n\n## 2. Two\n")
        (root / "core" / "a.hpp").write_text(
            "// docs/mathematics.md §2 holds\n// docs/mathematics.md §9 does not\n// see MATH.md\n")
        found = problems(root)
        expected = ["core/a.hpp:2: docs/mathematics.md has no section 9",
                    "core/a.hpp:3: cites MATH.md, which the repository does not hold"]
        if sorted(found) != sorted(expected):
            print("self-test failed:", found)
            return 1
    print("self-test: the two bad citations were found")
    return 0


def main():
    if "--self-test" in sys.argv:
        return self_test()
    root = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parents[2]
    found = problems(root)
    for line in found:
        print(line)
    count = sum(1 for _ in scanned_files(root))
    print(f"{count} files scanned, {len(found)} problems")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
