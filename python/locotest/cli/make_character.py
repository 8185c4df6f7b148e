"""``locotest make-character PATH --height ... --thigh ...``: a character file from a few proportions."""
from __future__ import annotations

from pathlib import Path

from .args import float_in, output_file

NAME = "make-character"
HELP = "write a character file of other proportions (the original editor's construction; the defaults give instant)"

PARAMETERS = {
    "height": "standing height, sole to the top of the head (m; default instant's 1.762506); sets the head unit",
    "thigh": "thigh length as a ratio to instant's", "shin": "shin length as a ratio to instant's",
    "upper_arm": "upper-arm length as a ratio to instant's", "forearm": "forearm length as a ratio to instant's",
    "trunk": "trunk (hip to neck) as a ratio to instant's",
    "hip_width": "hip spacing and pelvis width as a ratio to instant's",
    "foot_length": "foot and toe length as a ratio to instant's", "foot_width": "foot width as a ratio to instant's",
    "density": "kg/m^3 of every nominal solid (default 900)", "mass": "total mass (kg); sets the density instead",
}


def add_arguments(m) -> None:
    from ..character_generator import BOUNDS
    m.add_argument("path", type=output_file, help="the character file to write (JSON)")
    m.add_argument("--name", default=None, help="the character's name (default: the file's stem)")
    for k, text in PARAMETERS.items():
        lo, hi, _ = BOUNDS[k]
        m.add_argument("--" + k.replace("_", "-"), dest=k, type=float_in(lo, hi), default=None,
                       help=f"{text}; {lo:g} to {hi:g}")


def run(a) -> None:
    from ..character_generator import make_character
    params = {k: getattr(a, k) for k in PARAMETERS if getattr(a, k) is not None}
    # a parameter it cannot build is its ValueError: "locotest make-character: error: ...", exit status 2
    d = make_character(a.path, name=a.name or Path(a.path).stem, **params)
    print(f"{a.path}: {d['description']}")
