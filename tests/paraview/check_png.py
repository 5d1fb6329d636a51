"""Checks that a PNG written by render_fig9.py has content: the expected
size, a body that is not background, and the colours of the Vm map on
the fibers (both the resting blue and the depolarized red of action
potentials), outside the scalar bars. Standard library only.

    python3 check_png.py IMAGE.png WIDTH HEIGHT [--no-vm]

--no-vm: a time at which no action potential is on its way (no red).
"""
import struct
import sys
import zlib


def read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(path + " is not a PNG file")
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", chunk)
        elif kind == b"IDAT":
            idat += chunk
        pos += 12 + length
    width, height, depth, colour, _, _, interlace = header
    if depth != 8 or colour not in (2, 6) or interlace:
        raise ValueError("unexpected PNG format %s" % (header,))
    channels = 3 if colour == 2 else 4
    raw, stride = zlib.decompress(idat), width * channels
    rows, previous, pos = [], bytearray(stride), 0
    for _ in range(height):
        kind, line = raw[pos], bytearray(raw[pos + 1:pos + 1 + stride])
        pos += 1 + stride
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b, c = previous[i], previous[i - channels] if i >= channels else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(line[j:j + 3]) for j in range(0, stride, channels)])
        previous = line
    return width, height, rows


def main(path, width, height, with_vm=True):
    w, h, rows = read_png(path)
    if (w, h) != (width, height):
        sys.exit("check_png: %s is %dx%d, expected %dx%d" % (path, w, h, width, height))
    # Above the scalar bars (the lower quarter), which hold every colour of
    # their maps whatever the data.
    pixels = [p for row in rows[:int(0.72 * h)] for p in row]
    drawn = sum(1 for p in pixels if p != (255, 255, 255)) / len(pixels)
    blue = sum(1 for r, g, b in pixels if b > 120 and r < 60 and g < 60)
    red = sum(1 for r, g, b in pixels if r > 150 and g < 60 and b < 60)
    print("check_png: %.1f %% drawn, %d blue (resting) and %d red (depolarized) pixels" % (100 * drawn, blue, red))
    if drawn < 0.03:
        sys.exit("check_png: the image is nearly empty")
    if blue < 100 or (with_vm and red < 20):
        sys.exit("check_png: the fibers' Vm colours are missing")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), "--no-vm" not in sys.argv[4:])
