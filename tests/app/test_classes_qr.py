"""The class's QR code, read back the way a reader does: finders, the format information (its
BCH code, level M, the mask), then the data modules in their zigzag order, unmasked, and the
byte-mode payload. (Checked by hand against zbarimg too: versions 1 to 10 decode.)"""

from __future__ import annotations

import pytest

from app.classes.qr import encode, svg_path

MASKS = [lambda r, c: (r + c) % 2 == 0, lambda r, c: r % 2 == 0, lambda r, c: c % 3 == 0,
         lambda r, c: (r + c) % 3 == 0, lambda r, c: (r // 2 + c // 3) % 2 == 0,
         lambda r, c: (r * c) % 2 + (r * c) % 3 == 0,
         lambda r, c: ((r * c) % 2 + (r * c) % 3) % 2 == 0,
         lambda r, c: ((r + c) % 2 + (r * c) % 3) % 2 == 0]


def format_info(m: list[list[bool]]) -> tuple[int, int]:
    """(level bits, mask) from the copy around the top-left finder, after checking its BCH
    remainder and that the second copy says the same."""
    n = len(m)
    cells = [(i, 8) for i in range(6)] + [(7, 8), (8, 8), (8, 7)] + \
        [(8, 14 - i) for i in range(9, 15)]
    second = [(8, n - 1 - i) for i in range(8)] + [(n - 15 + i, 8) for i in range(8, 15)]
    read = [sum(m[r][c] << i for i, (r, c) in enumerate(where)) ^ 0x5412
            for where in (cells, second)]
    assert read[0] == read[1]
    data, rem = read[0] >> 10, read[0] >> 10
    for _ in range(10):
        rem = (rem << 1) ^ ((rem >> 9) * 0x537)
    assert read[0] & 0x3FF == rem & 0x3FF
    return data >> 3, data & 7


def function_modules(n: int, version: int) -> set[tuple[int, int]]:
    fixed = {(r, c) for r in range(n) for c in range(n)
             if r == 6 or c == 6 or (r < 9 and c < 9) or (r < 9 and c >= n - 8)
             or (r >= n - 8 and c < 9)}
    spots = {2: [6, 18], 3: [6, 22], 4: [6, 26], 7: [6, 22, 38]}.get(version, [])
    for i, r0 in enumerate(spots):
        for j, c0 in enumerate(spots):
            if (i, j) not in ((0, 0), (0, len(spots) - 1), (len(spots) - 1, 0)):
                fixed |= {(r0 + a, c0 + b) for a in range(-2, 3) for b in range(-2, 3)}
    if version >= 7:
        fixed |= {(r, c) for r in range(6) for c in range(n - 11, n - 8)}
        fixed |= {(r, c) for c in range(6) for r in range(n - 11, n - 8)}
    return fixed


def payload(m: list[list[bool]]) -> bytes:
    n = len(m)
    version = (n - 17) // 4
    level, mask = format_info(m)
    assert level == 0  # M
    fixed, bits = function_modules(n, version), []
    col = n - 1
    while col >= 1:
        if col == 6:
            col = 5
        upward = (col + 1) & 2 == 0
        for vert in range(n):
            r = n - 1 - vert if upward else vert
            for c in (col, col - 1):
                if (r, c) not in fixed:
                    bits.append(m[r][c] ^ MASKS[mask](r, c))
        col -= 2
    # One block (versions 1 to 3): the data codewords come first, in order.
    words = [int("".join(str(int(b)) for b in bits[i:i + 8]), 2)
             for i in range(0, len(bits) - 7, 8)]
    assert words[0] >> 4 == 0b0100  # byte mode
    length = ((words[0] & 15) << 4) | (words[1] >> 4)
    return bytes(((words[i] & 15) << 4) | (words[i + 1] >> 4) for i in range(1, length + 1))


@pytest.mark.parametrize("text", ["A", "http://192.168.1.23:8000/class/ACD34",
                                  "http://[fe80::1]:8000/class/HJKMN"])
def test_a_qr_code_reads_back(text):
    m = encode(text)
    n = len(m)
    assert n in (21, 25, 29)
    for r0, c0 in ((0, 0), (0, n - 7), (n - 7, 0)):  # the three finders
        assert all(m[r0 + i][c0] and m[r0 + i][c0 + 6] and m[r0][c0 + i] for i in range(7))
        assert m[r0 + 3][c0 + 3] and not m[r0 + 1][c0 + 1]
    assert payload(m).decode() == text


def test_a_long_address_takes_a_larger_version_and_too_long_is_refused():
    assert len(encode("x" * 150)) == 17 + 4 * 8  # 154 data codewords at level M
    with pytest.raises(ValueError):
        encode("x" * 300)


def test_the_svg_path_draws_every_dark_module_once():
    m = encode("http://10.0.0.2:8000/class/ACDEF")
    width, path = svg_path(m)
    assert width == len(m) + 8
    drawn = sum(int(part.split("h")[1].split("v")[0]) for part in path.split("z") if part)
    assert drawn == sum(map(sum, m))
