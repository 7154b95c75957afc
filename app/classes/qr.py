"""A small QR code encoder (ISO/IEC 18004: byte mode, error correction level M, versions 1 to
10, the mask that scores best by the standard's four rules), so the class's address is drawn
by the app itself, offline.

A student URL is some 40 bytes (version 3 or 4); version 10 takes 213. Written here rather
than a dependency: the project allows few, and this is one page of well-specified arithmetic.
"""

from __future__ import annotations

# Level M, per version: (error-correction codewords per block, [(blocks, data codewords)]).
BLOCKS = {1: (10, [(1, 16)]), 2: (16, [(1, 28)]), 3: (26, [(1, 44)]), 4: (18, [(2, 32)]),
          5: (24, [(2, 43)]), 6: (16, [(4, 27)]), 7: (18, [(4, 31)]),
          8: (22, [(2, 38), (2, 39)]), 9: (22, [(3, 36), (2, 37)]),
          10: (26, [(4, 43), (1, 44)])}
ALIGNMENT = {1: [], 2: [6, 18], 3: [6, 22], 4: [6, 26], 5: [6, 30], 6: [6, 34],
             7: [6, 22, 38], 8: [6, 24, 42], 9: [6, 26, 46], 10: [6, 28, 50]}
LEVEL_M = 0b00  # the format's two bits for level M


def _gf_mul(x: int, y: int) -> int:
    """Product in GF(2^8) modulo x^8 + x^4 + x^3 + x^2 + 1 (0x11D)."""
    z = 0
    for i in range(7, -1, -1):
        z = (z << 1) ^ ((z >> 7) * 0x11D)
        z ^= ((y >> i) & 1) * x
    return z


def _generator(degree: int) -> list[int]:
    """The Reed-Solomon generator's coefficients (highest first, leading 1 left out)."""
    poly = [0] * (degree - 1) + [1]
    root = 1
    for _ in range(degree):
        for j in range(degree):
            poly[j] = _gf_mul(poly[j], root)
            if j + 1 < degree:
                poly[j] ^= poly[j + 1]
        root = _gf_mul(root, 2)
    return poly


def _ec(data: list[int], degree: int) -> list[int]:
    gen, rest = _generator(degree), [0] * degree
    for byte in data:
        factor = byte ^ rest.pop(0)
        rest.append(0)
        for i, g in enumerate(gen):
            rest[i] ^= _gf_mul(g, factor)
    return rest


def _version_for(n: int) -> int:
    for version, (_, groups) in BLOCKS.items():
        capacity = sum(b * d for b, d in groups)
        header = 4 + (8 if version < 10 else 16)
        if header + 8 * n <= 8 * capacity:
            return version
    raise ValueError(f"{n} bytes do not fit a version 10 QR code (213 at most)")


def _codewords(data: bytes, version: int) -> list[int]:
    ec_len, groups = BLOCKS[version]
    capacity = sum(b * d for b, d in groups)
    bits = [0, 1, 0, 0]  # byte mode
    count_bits = 8 if version < 10 else 16
    bits += [(len(data) >> i) & 1 for i in range(count_bits - 1, -1, -1)]
    for byte in data:
        bits += [(byte >> i) & 1 for i in range(7, -1, -1)]
    bits += [0] * min(4, 8 * capacity - len(bits))  # terminator
    bits += [0] * (-len(bits) % 8)
    words = [int("".join(map(str, bits[i:i + 8])), 2) for i in range(0, len(bits), 8)]
    pad = [0xEC, 0x11]
    words += [pad[i % 2] for i in range(capacity - len(words))]
    blocks, at = [], 0
    for count, size in groups:
        for _ in range(count):
            blocks.append(words[at:at + size])
            at += size
    ecs = [_ec(b, ec_len) for b in blocks]
    out = [b[i] for i in range(max(map(len, blocks))) for b in blocks if i < len(b)]
    return out + [e[i] for i in range(ec_len) for e in ecs]


MASKS = [lambda r, c: (r + c) % 2 == 0, lambda r, c: r % 2 == 0, lambda r, c: c % 3 == 0,
         lambda r, c: (r + c) % 3 == 0, lambda r, c: (r // 2 + c // 3) % 2 == 0,
         lambda r, c: (r * c) % 2 + (r * c) % 3 == 0,
         lambda r, c: ((r * c) % 2 + (r * c) % 3) % 2 == 0,
         lambda r, c: ((r + c) % 2 + (r * c) % 3) % 2 == 0]


class _Symbol:
    def __init__(self, version: int):
        self.version, self.size = version, 17 + 4 * version
        self.dark = [[False] * self.size for _ in range(self.size)]
        self.fixed = [[False] * self.size for _ in range(self.size)]

    def set(self, r: int, c: int, dark: bool) -> None:
        self.dark[r][c], self.fixed[r][c] = dark, True

    def functions(self) -> None:
        n = self.size
        for i in range(n):  # timing patterns
            self.set(6, i, i % 2 == 0)
            self.set(i, 6, i % 2 == 0)
        for r0, c0 in ((3, 3), (3, n - 4), (n - 4, 3)):  # finders with their separators
            for dr in range(-4, 5):
                for dc in range(-4, 5):
                    r, c = r0 + dr, c0 + dc
                    if 0 <= r < n and 0 <= c < n:
                        d = max(abs(dr), abs(dc))
                        self.set(r, c, d not in (2, 4))
        spots = ALIGNMENT[self.version]
        for i, r0 in enumerate(spots):
            for j, c0 in enumerate(spots):
                if (i, j) in ((0, 0), (0, len(spots) - 1), (len(spots) - 1, 0)):
                    continue  # where the finders are
                for dr in range(-2, 3):
                    for dc in range(-2, 3):
                        self.set(r0 + dr, c0 + dc, max(abs(dr), abs(dc)) != 1)
        self.format_bits(0)  # reserved now, written with the chosen mask
        if self.version >= 7:
            rem = self.version
            for _ in range(12):
                rem = (rem << 1) ^ ((rem >> 11) * 0x1F25)
            bits = self.version << 12 | rem
            for i in range(18):
                dark = (bits >> i) & 1 == 1
                a, b = n - 11 + i % 3, i // 3
                self.set(b, a, dark)
                self.set(a, b, dark)

    def format_bits(self, mask: int) -> None:
        n = self.size
        data = LEVEL_M << 3 | mask
        rem = data
        for _ in range(10):
            rem = (rem << 1) ^ ((rem >> 9) * 0x537)
        bits = (data << 10 | rem) ^ 0x5412
        bit = [(bits >> i) & 1 == 1 for i in range(15)]
        for i in range(6):
            self.set(i, 8, bit[i])
        self.set(7, 8, bit[6])
        self.set(8, 8, bit[7])
        self.set(8, 7, bit[8])
        for i in range(9, 15):
            self.set(8, 14 - i, bit[i])
        for i in range(8):
            self.set(8, n - 1 - i, bit[i])
        for i in range(8, 15):
            self.set(n - 15 + i, 8, bit[i])
        self.set(n - 8, 8, True)  # the dark module

    def place(self, words: list[int]) -> None:
        n, i, total = self.size, 0, 8 * len(words)
        right = n - 1
        while right >= 1:
            if right == 6:
                right = 5  # the vertical timing pattern
            upward = (right + 1) & 2 == 0
            for vert in range(n):
                r = n - 1 - vert if upward else vert
                for c in (right, right - 1):
                    if not self.fixed[r][c] and i < total:
                        self.dark[r][c] = (words[i >> 3] >> (7 - (i & 7))) & 1 == 1
                        i += 1
            right -= 2

    def masked(self, mask: int) -> list[list[bool]]:
        f = MASKS[mask]
        return [[d ^ (not fx and f(r, c)) for c, (d, fx) in enumerate(zip(row, fixed,
                                                                             strict=True))]
                for r, (row, fixed) in enumerate(zip(self.dark, self.fixed, strict=True))]


def _penalty(m: list[list[bool]]) -> int:
    n, score = len(m), 0
    lines = m + [list(col) for col in zip(*m, strict=True)]
    for line in lines:
        run, prev = 0, None
        for d in line:
            run = run + 1 if d == prev else 1
            prev = d
            if run == 5:
                score += 3
            elif run > 5:
                score += 1
        text = "".join("1" if d else "0" for d in line)
        for pattern in ("10111010000", "00001011101"):
            start = text.find(pattern)
            while start >= 0:
                score += 40
                start = text.find(pattern, start + 1)
    for r in range(n - 1):
        for c in range(n - 1):
            if m[r][c] == m[r][c + 1] == m[r + 1][c] == m[r + 1][c + 1]:
                score += 3
    dark = sum(map(sum, m))
    score += 10 * (abs(dark * 20 - n * n * 10) // (n * n))
    return score


def encode(text: str) -> list[list[bool]]:
    """The QR code of ``text`` (UTF-8, byte mode, level M): rows of modules, True = dark,
    without the quiet zone."""
    data = text.encode()
    version = _version_for(len(data))
    words = _codewords(data, version)
    best = None
    for mask in range(8):
        symbol = _Symbol(version)
        symbol.functions()
        symbol.place(words)
        symbol.format_bits(mask)
        m = symbol.masked(mask)
        score = _penalty(m)
        if best is None or score < best[0]:
            best = (score, m)
    return best[1]


def svg_path(modules: list[list[bool]], quiet: int = 4) -> tuple[int, str]:
    """The width in modules (with a ``quiet`` zone each side) and an SVG path drawing the
    dark modules, one unit square each, row runs merged."""
    parts = []
    for r, row in enumerate(modules):
        c = 0
        while c < len(row):
            if row[c]:
                start = c
                while c < len(row) and row[c]:
                    c += 1
                parts.append(f"M{start + quiet},{r + quiet}h{c - start}v1h{start - c}z")
            else:
                c += 1
    return len(modules) + 2 * quiet, "".join(parts)
