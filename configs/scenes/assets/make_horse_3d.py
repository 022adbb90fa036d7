"""Write horse_3d.stl: the 2D outline horse.csv (scaled to metres as in elastic_horse.yaml) extruded 0.16 m.

    python configs/scenes/assets/make_horse_3d.py      # needs shapely and mapbox-earcut (the `assets` extra)
"""

from pathlib import Path

import numpy as np

from experiments.scene.shapes import extrude_outline

HERE = Path(__file__).resolve().parent
SCALE = 0.0055  # m per unit of horse.csv: about 0.51 m long and 0.54 m tall
DEPTH = 0.16  # m, body thickness


def main() -> None:
    outline = np.loadtxt(HERE / "horse.csv", delimiter=",", ndmin=2) * SCALE
    prism = extrude_outline(outline, DEPTH)
    assert prism.is_watertight and prism.volume > 0
    prism.export(HERE / "horse_3d.stl")
    print(f"horse_3d.stl: {len(prism.faces)} triangles, volume {prism.volume:.4f} m^3, extent {prism.extents} m")


if __name__ == "__main__":
    main()
