"""Photos as a phone stores them, made and read by Pillow (the third party).

    pillow_exif.py write SRC OUT SPEC_JSON
        Turns SRC's pixels away from upright the way a phone's sensor stores
        them for EXIF Orientation SPEC["orientation"], writes them to OUT as
        a JPEG (quality 95) with that Orientation and the GPS / focal tags in
        SPEC, then checks that Pillow's own exif_transpose of OUT looks like
        SRC again, and writes Pillow's upright pixels of OUT to OUT.rgb.

    pillow_exif.py read SRC
        Prints, as JSON, the EXIF fields mapit reads, as Pillow reads them.

    pillow_exif.py pixels OUTDIR SRC...
        Writes Pillow's RGB pixels of each SRC, as stored, to OUTDIR/<i>.rgb.
"""

import json
import sys

from PIL import Image, ImageChops, ImageOps, ImageStat

T = Image.Transpose
# What undoes exif_transpose for each orientation (2–5 and 7 undo
# themselves; 6 is shown turned clockwise, so it is stored turned the
# other way, and 8 the reverse).
STORE = {
    2: T.FLIP_LEFT_RIGHT,
    3: T.ROTATE_180,
    4: T.FLIP_TOP_BOTTOM,
    5: T.TRANSPOSE,
    6: T.ROTATE_90,
    7: T.TRANSVERSE,
    8: T.ROTATE_270,
}
GPS_IFD, EXIF_IFD = 0x8825, 0x8769


def write(src, out, spec):
    upright = Image.open(src).convert("RGB")
    o = spec["orientation"]
    # "turn" stores the pixels turned for another orientation than the one
    # written: a file whose EXIF lies, to show what ignoring it costs.
    turn = spec.get("turn", o)
    stored = upright.transpose(STORE[turn]) if turn in STORE else upright
    exif = Image.Exif()
    exif[0x0112] = o
    gps = exif.get_ifd(GPS_IFD)
    if "lat" in spec:
        gps[1] = spec["lat_ref"]
        gps[2] = tuple(spec["lat"])
        gps[3] = spec["lon_ref"]
        gps[4] = tuple(spec["lon"])
    if "altitude" in spec:
        gps[5] = bytes([spec["altitude_ref"]])
        gps[6] = spec["altitude"]
    if "direction" in spec:
        gps[16] = spec["direction_ref"]
        gps[17] = spec["direction"]
    ex = exif.get_ifd(EXIF_IFD)
    for key, tag in [
        ("focal_length", 0x920A),
        ("focal_length_35mm", 0xA405),
        ("focal_plane_x", 0xA20E),
        ("focal_plane_y", 0xA20F),
        ("focal_plane_unit", 0xA210),
        ("pixel_x", 0xA002),
        ("pixel_y", 0xA003),
    ]:
        if key in spec:
            ex[tag] = spec[key]
    stored.save(out, quality=95, exif=exif)

    back = Image.open(out)
    assert back.getexif()[0x0112] == o
    if turn != o:
        return
    shown = ImageOps.exif_transpose(back).convert("RGB")
    assert shown.size == upright.size, (shown.size, upright.size)
    diff = ImageStat.Stat(ImageChops.difference(shown, upright)).mean
    assert max(diff) < 3, diff
    with open(out + ".rgb", "wb") as f:
        f.write(shown.tobytes())


def read(src):
    exif = Image.open(src).getexif()
    gps = exif.get_ifd(GPS_IFD)
    ex = exif.get_ifd(EXIF_IFD)

    def deg(v, ref, negative):
        d = float(v[0]) + float(v[1]) / 60 + float(v[2]) / 3600
        return -d if ref == negative else d

    fields = {
        "orientation": exif.get(0x0112),
        "lat": deg(gps[2], gps.get(1), "S") if 2 in gps else None,
        "lon": deg(gps[4], gps.get(3), "W") if 4 in gps else None,
        "altitude": (-1 if gps.get(5) in (1, b"\x01") else 1) * float(gps[6])
        if 6 in gps
        else None,
        "direction": float(gps[17]) if 17 in gps else None,
        "focal_length": float(ex[0x920A]) if 0x920A in ex else None,
        "focal_length_35mm": ex.get(0xA405),
        "size": Image.open(src).size,
    }
    print(json.dumps(fields))


if __name__ == "__main__":
    if sys.argv[1] == "write":
        write(sys.argv[2], sys.argv[3], json.loads(sys.argv[4]))
    elif sys.argv[1] == "read":
        read(sys.argv[2])
    else:
        for i, src in enumerate(sys.argv[3:]):
            with open(f"{sys.argv[2]}/{i}.rgb", "wb") as f:
                f.write(Image.open(src).convert("RGB").tobytes())
