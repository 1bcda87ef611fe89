#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Worst-case stack of an ARM firmware image, and the call path that reaches it.

  stack.py <elf> <build-dir> [--budget BYTES] [--painted BYTES] [--nested N]

Frames and call edges come from gcc's -fstack-usage/-fcallgraph-info=su output (the .ci files
under <build-dir>); the linked image adds what gcc cannot see: library functions (libgcc's soft
double, libm, memcpy) get their frame from their prologue in the disassembly, every direct call
and tail call in the image is an edge (veneers resolved to their target), and indirect calls are
bounded by every function whose address is stored in the image's data: vtables, function-pointer
tables, .init_array (the vector table itself excluded: those are the entry points). A recursion
or a dynamically sized frame fails the check: the bound would not be one.

Entry points are Reset_Handler (the thread) and every distinct handler in .isr_vector. The
total is the thread's worst path plus N nested exceptions (default 1), each an extended
exception frame with the FP context (26 words + 4 bytes of alignment = 108 bytes, ARMv7-M B1.5.7)
plus the deepest handler's own path.
"""
import argparse
import glob
import os
import re
import struct
import subprocess
import sys

EXC_FRAME_FP = 108


def run(cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


class Elf:
    """The few parts of an ELF32 little-endian file this script needs."""

    def __init__(self, path):
        self.data = open(path, "rb").read()
        d = self.data
        if d[:4] != b"\x7fELF" or d[4] != 1 or d[5] != 1:
            raise SystemExit(f"stack.py: {path} is not an ELF32 LE file")
        shoff, = struct.unpack_from("<I", d, 0x20)
        shentsize, shnum, shstrndx = struct.unpack_from("<HHH", d, 0x2E)
        secs = []
        for i in range(shnum):
            name, typ, flags, addr, off, size = struct.unpack_from("<IIIIII", d, shoff + i * shentsize)
            secs.append([name, typ, flags, addr, off, size])
        stroff = secs[shstrndx][4]
        self.sections = []
        for name, typ, flags, addr, off, size in secs:
            end = d.index(b"\0", stroff + name)
            self.sections.append((d[stroff + name:end].decode(), typ, flags, addr, off, size))

    def section(self, name):
        for s in self.sections:
            if s[0] == name:
                return s
        return None

    def words(self, name):
        s = self.section(name)
        if s is None or s[1] == 8:  # SHT_NOBITS
            return []
        _, _, _, addr, off, size = s
        return [(addr + i, struct.unpack_from("<I", self.data, off + i)[0]) for i in range(0, size - 3, 4)]


def parse_ci(build_dir):
    frames, edges, dynamic, indirect_callers = {}, {}, set(), set()
    node_re = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
    edge_re = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
    files = glob.glob(os.path.join(build_dir, "**", "*.ci"), recursive=True)
    if not files:
        raise SystemExit(f"stack.py: no .ci files under {build_dir} (built with -fcallgraph-info=su?)")

    def key(title):
        return title.rsplit(":", 1)[-1] if ":" in title else title

    for path in files:
        for line in open(path, encoding="utf-8", errors="replace"):
            m = node_re.search(line)
            if m:
                k = key(m.group(1))
                sm = re.search(r"(\d+) bytes \(([a-z,]+)\)", m.group(2))
                if sm:
                    frames[k] = max(frames.get(k, 0), int(sm.group(1)))
                    if "dynamic" in sm.group(2) and "bounded" not in sm.group(2):
                        dynamic.add(k)
                continue
            m = edge_re.search(line)
            if m:
                src, dst = key(m.group(1)), key(m.group(2))
                if dst == "__indirect_call":
                    indirect_callers.add(src)
                else:
                    edges.setdefault(src, set()).add(dst)
    return frames, edges, dynamic, indirect_callers


def count_regs(reglist):
    n = 0
    for part in reglist.split(","):
        part = part.strip()
        m = re.match(r"([rsd])(\d+)-[rsd](\d+)", part)
        if m:
            n += (int(m.group(3)) - int(m.group(2)) + 1) * (8 if m.group(1) == "d" else 4)
        elif part.startswith("d"):
            n += 8
        elif part:
            n += 4
    return n


def parse_disasm(elf_path):
    """Per function: stack bytes its own code reserves, direct callees, indirect call sites."""
    out = run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", elf_path])
    funcs = {}
    cur = None
    head_re = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
    for line in out.splitlines():
        m = head_re.match(line)
        if m:
            cur = m.group(2)
            funcs.setdefault(cur, {"frame": 0, "calls": set(), "indirect": [], "ins": []})
            continue
        if cur is None or ":\t" not in line:
            continue
        addr_s, ins = line.split(":\t", 1)
        ins = ins.strip().replace("\t", " ")
        f = funcs[cur]
        f["ins"].append((int(addr_s.strip(), 16), ins))
        m = re.match(r"(push|stmdb\s+sp!,|vpush|vstmdb\s+sp!,)(?:\.w)?\s*\{([^}]*)\}", ins.replace("\t", " "))
        if m and (m.group(1).startswith("push") or m.group(1).startswith("vpush") or "sp!" in m.group(1)):
            f["frame"] += count_regs(m.group(2))
            continue
        m = re.match(r"sub(?:w|\.w|s)?\s+sp,\s*(?:sp,\s*)?#(\d+)", ins.replace("\t", " "))
        if m:
            f["frame"] += int(m.group(1))
            continue
        m = re.search(r"\[sp, #-(\d+)\]!", ins)
        if m:
            f["frame"] += int(m.group(1))
        m = re.match(r"(bl|blx|b|b\.w|b\.n)\s+[0-9a-f]+ <([^>+]+)>", ins.replace("\t", " "))
        if m and (m.group(1) in ("bl", "blx") or m.group(2) != cur):
            tgt = m.group(2)
            if tgt.endswith("_veneer") and tgt.startswith("__"):
                tgt = tgt[2:-len("_veneer")]
            if tgt != cur:
                f["calls"].add(tgt)
            continue
        m = re.match(r"(blx|bx)\s+(r\d+|ip)$", ins)
        if m:
            f["indirect"].append(vtable_slot(f["ins"], len(f["ins"]) - 1, m.group(2)))
    for f in funcs.values():
        del f["ins"]
    return funcs


NOT_A_WRITE = ("str", "cmp", "cmn", "tst", "teq", "push", "stm", "b", "vstr", "vpush", "it", "cbz", "cbnz", "pld")
BRANCH_RE = re.compile(r"(b(?:eq|ne|cs|cc|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?(?:\.n|\.w)?|cbn?z) (?:r\d+, )?([0-9a-f]+) <")


def ends_flow(ins):
    """An instruction after which the next one is reached only by a branch."""
    op = ins.split(" ", 1)[0]
    return (op in ("b", "b.n", "b.w") or (op.startswith(("pop", "ldmia")) and "pc" in ins) or ins == "bx lr")


def vtable_slot(code, idx, reg):
    """The vtable slot a `blx reg` at code[idx] calls through: the load that last wrote reg, on
    every path that reaches the call (linear predecessors and branches into it), must be
    ldr reg, [rX, #off]. None when any path disagrees or cannot be followed."""

    def preds(i):
        p = [i - 1] if (i > 0 and not ends_flow(code[i - 1][1])) else []
        for j, (_, other) in enumerate(code):
            bm = BRANCH_RE.match(other)
            if bm and int(bm.group(2), 16) == code[i][0]:
                p.append(j)
        return p

    slots, seen = set(), set()
    work = [(p, 1) for p in preds(idx)]
    if not work:
        return None
    while work:
        i, depth = work.pop()
        if depth > 32:
            return None
        if i in seen:
            continue
        seen.add(i)
        ins = code[i][1]
        op, _, rest = ins.partition(" ")
        ops = [x.strip() for x in rest.split(",")]
        if ops and ops[0] == reg and not op.startswith(NOT_A_WRITE):
            mm = re.match(r"ldr(?:\.w)? " + reg + r", \[r\d+(?:, #(\d+))?\]$", ins)
            if not mm:
                return None
            slots.add(int(mm.group(1) or 0) // 4)
            continue
        p = preds(i)
        if not p:
            return None  # reached the entry without finding the load
        work.extend((x, depth + 1) for x in p)
    return slots.pop() if len(slots) == 1 else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("elf")
    ap.add_argument("build_dir")
    ap.add_argument("--budget", type=int, default=0)
    ap.add_argument("--painted", type=int, default=-1, help="a measured high-water mark to check against")
    ap.add_argument("--nested", type=int, default=1, help="exception levels on top of the thread")
    args = ap.parse_args()

    elf = Elf(args.elf)
    syms = {}  # address (thumb bit clear) -> name, functions only
    for line in run(["arm-none-eabi-nm", "--defined-only", args.elf]).splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1] in "TtWw" and not parts[2].startswith("$"):
            syms.setdefault(int(parts[0], 16) & ~1, parts[2])
    frames_ci, edges_ci, dynamic, ind_ci = parse_ci(args.build_dir)
    dis = parse_disasm(args.elf)
    names = set(dis)
    # Aliases (the weak IRQ handlers) share an address: name each address as the disassembly does.
    for line in run(["arm-none-eabi-nm", "--defined-only", args.elf]).splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] in names:
            syms[int(parts[0], 16) & ~1] = parts[2]

    # Indirect-call targets: code addresses stored anywhere in the image's data.
    # Indirect-call targets: every function whose address the image stores, found through the
    # R_ARM_ABS32 relocations the link kept (-Wl,--emit-relocs), so a constant that merely equals
    # a code address is not one. Vtables, function-pointer tables and literal pools all count.
    # The static constructors in .init_array are called only by the startup loop (runtime.hpp,
    # inlined into Reset_Handler): they are its indirect targets, nobody else's; the vector table
    # holds the entry points.
    alloc = [(s_[3], s_[3] + s_[5], s_[0]) for s_ in elf.sections if (s_[2] & 0x2) and s_[1] != 8]
    word_at = {}
    for lo, hi, name in alloc:
        for a, w in elf.words(name):
            word_at[a] = (w, name)
    relocs = 0
    targets, init_targets = set(), set()
    for line in run(["arm-none-eabi-readelf", "-rW", args.elf]).splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[2] == "R_ARM_ABS32":
            a = int(parts[0], 16)
            if a not in word_at:
                continue
            w, sec = word_at[a]
            relocs += 1
            if (w & 1) and (w & ~1) in syms and sec not in (".isr_vector", ".preinit_array", ".init_array",
                                                             ".fini_array"):
                targets.add(syms[w & ~1])
    if relocs == 0:
        raise SystemExit("stack.py: no relocations in the image: link it with -Wl,--emit-relocs")
    for name in (".preinit_array", ".init_array"):
        for _, w in elf.words(name):
            if (w & 1) and (w & ~1) in syms:
                init_targets.add(syms[w & ~1])
    handlers = []
    for _, w in elf.words(".isr_vector")[1:]:
        if w & 1 and (w & ~1) in syms:
            n = syms[w & ~1]
            if n not in handlers:
                handlers.append(n)
    targets -= set(handlers)

    # Vtable slots: a virtual call through slot k reaches only what sits at slot k of some vtable
    # (the layout is offset-to-top, RTTI pointer, then the slots). Calls whose slot is unknown,
    # and function-pointer tables, are bounded by every stored address.
    vt_slots = {}
    for line in run(["arm-none-eabi-nm", "-S", "--defined-only", args.elf]).splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3].startswith("_ZTV"):
            base, size = int(parts[0], 16), int(parts[1], 16)
            for k in range((size - 8) // 4):
                w = word_at.get(base + 8 + 4 * k, (0, ""))[0]
                if (w & 1) and (w & ~1) in syms:
                    vt_slots.setdefault(k, set()).add(syms[w & ~1])
    in_vtables = set().union(*vt_slots.values()) if vt_slots else set()
    plain_targets = targets - in_vtables  # stored elsewhere too is still counted below

    def frame(fn):
        return max(frames_ci.get(fn, 0), dis.get(fn, {}).get("frame", 0))

    def callees(fn):
        c = set(edges_ci.get(fn, set())) | set(dis.get(fn, {}).get("calls", set()))
        sites = dis.get(fn, {}).get("indirect", [])
        if fn in ind_ci and not sites:
            sites = [None]
        for slot in sites:
            c |= targets if slot is None else (vt_slots.get(slot, set()) | plain_targets)
        if sites and fn == "Reset_Handler":
            c |= init_targets
        return {x for x in c if x in names and x != fn}

    memo, stack = {}, []

    def worst(fn):
        if fn in memo:
            return memo[fn]
        if fn in stack:
            cyc = stack[stack.index(fn):] + [fn]
            raise SystemExit("stack.py: recursion, no bound: " + " -> ".join(cyc))
        if fn in dynamic:
            raise SystemExit(f"stack.py: {fn} has a dynamically sized frame")
        stack.append(fn)
        best, path = 0, []
        for c in sorted(callees(fn)):
            d, p = worst(c)
            if d > best:
                best, path = d, p
        stack.pop()
        memo[fn] = (frame(fn) + best, [fn] + path)
        return memo[fn]

    if "Reset_Handler" not in names:
        raise SystemExit("stack.py: no Reset_Handler in the image")
    thread, tpath = worst("Reset_Handler")
    hworst, hpath = 0, []
    for h in handlers:
        if h == "Reset_Handler":
            continue
        d, p = worst(h)
        if d > hworst:
            hworst, hpath = d, p
    total = thread + args.nested * (EXC_FRAME_FP + hworst)

    demangled = dict(zip(tpath + hpath, run(["arm-none-eabi-c++filt"] + tpath + hpath).splitlines()))
    print(f"stack: {os.path.basename(args.elf)}: {len(names)} functions, {len(targets)} indirect-call targets "
          f"(+{len(init_targets)} static constructors), "
          f"{len(handlers)} vector entries")
    print("stack: worst thread path (frame / cumulative bytes):")
    cum = 0
    for fn in tpath:
        cum += frame(fn)
        print(f"  {frame(fn):5d} {cum:6d}  {demangled.get(fn, fn)}")
    print(f"stack: deepest handler path ({hworst} bytes): " + " -> ".join(demangled.get(f, f) for f in hpath))
    print(f"stack: total = thread {thread} + {args.nested} x (exception frame {EXC_FRAME_FP} + handler {hworst}) "
          f"= {total} bytes")
    rc = 0
    if args.budget:
        ok = total <= args.budget
        print(f"stack: budget {args.budget} bytes: {'ok' if ok else 'EXCEEDED'}")
        rc |= 0 if ok else 1
    if args.painted >= 0:
        ok = args.painted <= thread
        print(f"stack: painted high-water {args.painted} bytes <= static thread bound {thread}: "
              f"{'ok' if ok else 'VIOLATED (the analysis missed a path)'}")
        rc |= 0 if ok else 1
    return rc


if __name__ == "__main__":
    sys.exit(main())
