"""Write the synthetic metrology examples of this folder (run by hand; outputs are committed).

Synthetic, not measured: a pointer tool of known offset touching a fixed point from 6 flange
orientations; three frame points; a rectangular gauge (152.4 x 41.275 mm, the paper's) measured
5 times; 10 approaches to one point. Noise: 0.02 mm per coordinate. Seeded, so the files are
reproducible.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from kinverify.rotations import rapid_quaternion_from_rotation

HERE = Path(__file__).resolve().parent
rng = np.random.default_rng(2026)
NOISE = 0.02
EXTAX = "[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]"


def robtarget(name: str, pos, rot: Rotation) -> str:
    q = rapid_quaternion_from_rotation(rot)
    p = ",".join(f"{v:.3f}" for v in pos)
    return (f"  CONST robtarget {name}:=[[{p}],[{','.join(f'{v:.7f}' for v in q)}],"
            f"[0,0,0,0],{EXTAX}];")


# TCP: tool tip at (1.2, -0.8, 210.5) mm in the flange frame, fixed point in base
tcp = np.array([1.2, -0.8, 210.5])
fixed = np.array([820.0, -150.0, 430.0])
rots = Rotation.from_euler("xyz", [[180, 0, 0], [150, 20, 10], [210, -25, 0], [170, 10, 60],
                                   [195, -15, -50], [160, -30, 30]], degrees=True)
lines = ["MODULE TcpPoses", "  ! synthetic: flange poses (tool0) touching one point"]
moves = []
for i, r in enumerate(rots):
    pos = fixed - r.apply(tcp) + rng.normal(0, NOISE, 3)
    lines.append(robtarget(f"pTcp{i + 1}", pos, r))
    moves.append(f"    MoveL pTcp{i + 1}, v50, fine, tool0;")
lines += ["  PROC teach()", *moves, "  ENDPROC", "ENDMODULE", ""]
(HERE / "tcp_poses.mod").write_text("\n".join(lines))

# Work object: device frame turned 16 deg about x (the paper's inclined frame), in base
wobj = Rotation.from_euler("x", 16, degrees=True)
origin = np.array([900.0, 50.0, 380.0])
pts = {"X1": [0, 0, 0], "X2": [60, 0, 0], "Y1": [5, 70, 0]}
rows = ["name,x,y,z"] + [f"{k},{','.join(f'{v:.3f}' for v in origin + wobj.apply(p))}"
                         for k, p in pts.items()]
(HERE / "wobj_points.csv").write_text("# synthetic: 3-point work-object frame, base frame, mm\n"
                                      + "\n".join(rows) + "\n")

# Gauge: 152.4 x 41.275 mm rectangle, 5 replicates of its 4 corners
a, b = 152.4, 41.275
corners = np.array([[0, 0, 0], [a, 0, 0], [0, b, 0], [a, b, 0]])
gauge_rot = Rotation.from_euler("xyz", [1.0, -2.0, 25.0], degrees=True)
rows = ["name,x,y,z"]
for rep in range(1, 6):
    for c in range(4):
        p = origin + gauge_rot.apply(corners[c]) + rng.normal(0, NOISE, 3)
        rows.append(f"P{c + 1}_{rep},{','.join(f'{v:.3f}' for v in p)}")
(HERE / "gauge_corners.csv").write_text("# synthetic: gauge corners P<corner>_<replicate>, "
                                        "base frame, mm\n" + "\n".join(rows) + "\n")

# Repeatability: 10 approaches to one point
rows = ["x,y,z"] + [",".join(f"{v:.4f}" for v in fixed + rng.normal(0, 0.008, 3))
                    for _ in range(10)]
(HERE / "repeatability.csv").write_text("# synthetic: 10 approaches to one point, base, mm\n"
                                        + "\n".join(rows) + "\n")
