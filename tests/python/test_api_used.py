"""Every function the firmware's public headers declare has a caller somewhere else: in the
library, a platform, a target, the host, the tools or a test (a check once found vdc_kin_select with
none). A declared function nobody calls is dead weight in the interface and in flash."""
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]
DECL = re.compile(r"^[A-Za-z_][\w \t\*]*?\b(vdc_\w+)\s*\(", re.M)


def uses(name: str, text: str) -> int:
    """Occurrences that are neither a declaration nor a definition (those start a line with a type)."""
    total = len(re.findall(rf"\b{name}\b", text))
    decl = len(re.findall(rf"^[A-Za-z_][\w \t\*]*?\b{name}\s*\(", text, re.M))
    return total - decl


def test_every_declared_function_is_called():
    headers = sorted((ROOT / "firmware" / "include" / "vdc").glob("*.h"))
    sources = [p for d in ("firmware", "host", "tests", "tools") for p in (ROOT / d).rglob("*")
               if p.suffix in (".c", ".h", ".cpp", ".hpp", ".py") and p.is_file() and p.name != pathlib.Path(__file__).name]
    text = {p: p.read_text(errors="replace") for p in sources}
    unused = []
    for h in headers:
        for name in sorted(set(DECL.findall(text[h]))):
            if name.endswith("_t"):
                continue
            # called through a macro of its own header (VDC_PROF -> vdc_prof_mark): the macro's uses count
            names = [name] + re.findall(rf"^#define\s+(\w+)\b.*\b{name}\b", text[h], re.M)
            n = sum(uses(x, t) for x in names for p, t in text.items() if p != h)
            if n == 0:
                unused.append(f"{name} ({h.name})")
    assert unused == [], "declared but never called: " + ", ".join(unused)
