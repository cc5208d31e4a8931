#!/usr/bin/env python3
"""C register definitions from a CMSIS-SVD file (the STM32F405 port).

    python tools/svd_header.py SVD OUT.h --peripherals RCC,FLASH,USART1,... [--sha256 HEX]

For each named peripheral: a struct of its registers at their offsets (gaps
padded), its base address and a pointer macro, and for every field a _Pos and
a _Msk macro. Peripherals of one SVD groupName that share a register layout
share one struct and one set of field macros named after the group (USART1-3
and USART6: stm32_usart_t, USART_SR_RXNE_Msk); otherwise they are named after
the peripheral the layout comes from (TIM2, TIM5). The header also lists the
part's interrupts as an X-macro, STM32_IRQ_LIST(X), with X(NAME, number), the
names without their _IRQ suffix, and checks its own struct offsets at compile
time. Nothing in it is typed by hand: it is written to build/, never to git.
"""
from __future__ import annotations

import argparse
import hashlib
import pathlib
import sys
import xml.etree.ElementTree as ET


def num(s: str) -> int:
    return int(s.strip().lower(), 0)


def text(e, tag, default=""):
    t = e.findtext(tag)
    return " ".join(t.split()) if t is not None else default


def registers(p, P):
    """The registers of peripheral p (following derivedFrom), as (name, offset, size, description, fields)."""
    base = p
    while base.find("registers") is None and base.get("derivedFrom"):
        base = P[base.get("derivedFrom")]
    out = []
    for r in base.find("registers").findall("register"):
        fields = [(text(f, "name"), num(f.findtext("bitOffset")), num(f.findtext("bitWidth")), text(f, "description"))
                  for f in r.iter("field")]
        out.append((text(r, "name"), num(r.findtext("addressOffset")), num(r.findtext("size") or "0x20"),
                    text(r, "description"), tuple(sorted(fields, key=lambda x: x[1]))))
    return base, sorted(out, key=lambda x: (x[1], x[0]))


def layout_key(regs):
    return tuple((n, o, s, f) for n, o, s, _, f in regs)


def struct_lines(info: dict) -> list[str]:
    """One struct per register layout, its offsets checked at compile time, and the fields' positions and
    masks."""
    L = []
    done = set()
    for w, i in info.items():
        pre = i["prefix"]
        if pre in done:
            continue
        done.add(pre)
        st = f"stm32_{pre.lower()}_t"
        L.append(f"/* {pre}: {', '.join(k for k, j in info.items() if j['prefix'] == pre)} */")
        L.append("typedef struct {")
        at, pad, members = 0, 0, []
        for rn, off, size, desc, fields in i["regs"]:
            if off < at:      # an alias of the register before it at the same offset (TIM CCMRx_Input)
                L.append(f"    /* {rn} at 0x{off:03X}: the same register as the member above ({desc}) */")
                continue
            if off > at:
                L.append(f"    uint32_t reserved{pad}[{(off - at) // 4}];")
                pad += 1
            if size != 32:
                raise ValueError(f"{w}.{rn}: {size}-bit register, only 32-bit ones are handled")
            L.append(f"    volatile uint32_t {rn}; /* 0x{off:03X} {desc} */")
            members.append((rn, off))
            at = off + 4
        L.append(f"}} {st};")
        for rn, off in members:
            L.append(f"typedef char svd_check_{pre}_{rn}[(offsetof({st}, {rn}) == 0x{off:X}u) ? 1 : -1];")
        for rn, off, size, desc, fields in i["regs"]:
            for fn, bo, bw, fd in fields:
                m = (1 << bw) - 1
                L.append(f"#define {pre}_{rn}_{fn}_Pos {bo}u")
                L.append(f"#define {pre}_{rn}_{fn}_Msk (0x{m:X}u << {bo}u) /* {fd} */")
        L.append("")
    return L


def irq_lines(root) -> list[str]:
    """The part's interrupts in the SVD, as an X-macro list, and the highest number."""
    irqs = {}
    for p in root.iter("peripheral"):
        for q in p.findall("interrupt"):
            n = text(q, "name")
            irqs[num(q.findtext("value"))] = n[:-4] if n.endswith("_IRQ") else n
    L = [""]
    L.append("/* the part's interrupts in the SVD: X(NAME, number) */")
    L.append("#define STM32_IRQ_LIST(X) \\")
    L += [f"    X({irqs[k]}, {k}) \\" for k in sorted(irqs)]
    L.append("")
    L.append(f"#define STM32_SVD_IRQ_MAX {max(irqs)}")
    return L


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("svd")
    ap.add_argument("out")
    ap.add_argument("--peripherals", required=True, help="comma-separated SVD peripheral names")
    ap.add_argument("--sha256", help="refuse an SVD file whose SHA-256 differs")
    ap.add_argument("--source", default="", help="where the SVD came from (written into the header)")
    a = ap.parse_args(argv)
    raw = pathlib.Path(a.svd).read_bytes()
    digest = hashlib.sha256(raw).hexdigest()
    if a.sha256 and digest != a.sha256:
        print(f"svd_header: {a.svd}: SHA-256 {digest}, expected {a.sha256}", file=sys.stderr)
        return 1
    root = ET.fromstring(raw)
    P = {text(p, "name"): p for p in root.iter("peripheral")}
    want = [w.strip() for w in a.peripherals.split(",") if w.strip()]
    missing = [w for w in want if w not in P]
    if missing:
        print(f"svd_header: not in {a.svd}: {', '.join(missing)}", file=sys.stderr)
        return 1
    info = {}
    for w in want:
        base, regs = registers(P[w], P)
        group = text(P[w], "groupName") or text(base, "groupName") or text(base, "name")
        info[w] = {"base_name": text(base, "name"), "group": group, "regs": regs, "addr": num(P[w].findtext("baseAddress"))}
    # one struct per (group, layout); named after the group when the group has one layout among the chosen
    layouts: dict[str, set] = {}
    for w, i in info.items():
        layouts.setdefault(i["group"], set()).add(layout_key(i["regs"]))
    for w, i in info.items():
        i["prefix"] = i["group"] if len(layouts[i["group"]]) == 1 else i["base_name"]
    name = text(root, "name")
    guard = f"SVD_{name.upper()}_H"
    L = [f"/* {name} registers, generated by tools/svd_header.py from {pathlib.Path(a.svd).name}",
         f" * (SHA-256 {digest}){' ' + a.source if a.source else ''}. Do not edit: build/ only. */",
         f"#ifndef {guard}", f"#define {guard}", "#include <stddef.h>", "#include <stdint.h>", ""]
    try:
        L += struct_lines(info)
    except ValueError as e:
        print(f"svd_header: {e}", file=sys.stderr)
        return 1
    for w, i in info.items():
        L.append(f"#define {w}_BASE 0x{i['addr']:08X}u")
        L.append(f"#define {w} ((stm32_{i['prefix'].lower()}_t *){w}_BASE)")
    L += irq_lines(root)
    L.append(f"#endif /* {guard} */")
    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(L) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
