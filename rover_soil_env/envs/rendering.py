"""RGB frames of the quarter rover on soil (Pillow, no display needed)."""

from __future__ import annotations

import math

import numpy as np

from ..dynamics import RoverParameters
from ..extras import require
from .core import RoverBatch

Image = require("PIL.Image", "render", 'render_mode="rgb_array"')
ImageDraw = require("PIL.ImageDraw", "render", 'render_mode="rgb_array"')

WIDTH, HEIGHT = 480, 640
SKY, SOIL, RUT_EDGE = (236, 244, 252), (176, 132, 86), (120, 86, 52)
WHEEL, BODY, SPRING, FORCE, TEXT = (70, 70, 80), (60, 110, 180), (40, 40, 40), (200, 40, 40), (20, 20, 20)
FREE_LENGTH = 0.30  # drawn distance wheel centre -> body bottom at zero compression [m]
BODY_SIZE = (0.36, 0.12)  # [m]


def draw_frame(rover: RoverParameters, batch: RoverBatch, i: int) -> np.ndarray:
    """Frame of rover ``i`` of ``batch`` as an (HEIGHT, WIDTH, 3) uint8 array.

    Shows the soil surface, the rut left by the wheel, wheel, body, suspension and the soil
    force (red arrow, 1 px per 10 N) with the stage and time.
    """
    info = batch.info_one(i)
    z_s, z_us = info["z_s"], info["z_us"]
    rut = info["rut_depth"]
    stage = info["stage"]
    force = info["soil_force"]
    t = info["t"]
    r = rover.radius
    scale = HEIGHT / 1.3  # px per m; view from 0.2 m below to 1.1 m above the surface
    y_surface = HEIGHT - 0.2 * scale
    cx = WIDTH / 2

    def py(depth: float) -> float:  # depth below the surface (down +) -> pixel row
        return y_surface + depth * scale

    img = Image.new("RGB", (WIDTH, HEIGHT), SKY)
    draw = ImageDraw.Draw(img)
    draw.rectangle([0, y_surface, WIDTH, HEIGHT], fill=SOIL)
    if rut > 0:  # the rut is the trace of the wheel at its deepest point
        cy = py(rut - r)
        draw.ellipse(
            [cx - r * scale, cy - r * scale, cx + r * scale, cy + r * scale], fill=SKY, outline=RUT_EDGE, width=3
        )
        draw.rectangle([0, 0, WIDTH, y_surface - 1], fill=SKY)
        half = math.sqrt(max(0.0, r * r - (r - rut) ** 2)) * scale
        draw.line([0, y_surface, cx - half, y_surface], fill=RUT_EDGE, width=2)
        draw.line([cx + half, y_surface, WIDTH, y_surface], fill=RUT_EDGE, width=2)
    else:
        draw.line([0, y_surface, WIDTH, y_surface], fill=RUT_EDGE, width=2)
    wy = py(z_us - r)  # wheel centre
    draw.ellipse([cx - r * scale, wy - r * scale, cx + r * scale, wy + r * scale], fill=WHEEL, outline=TEXT)
    draw.ellipse([cx - 4, wy - 4, cx + 4, wy + 4], fill=SKY)
    d = z_s - z_us
    body_bottom = wy - (FREE_LENGTH - d) * scale
    bw, bh = BODY_SIZE[0] * scale, BODY_SIZE[1] * scale
    draw.rectangle([cx - bw / 2, body_bottom - bh, cx + bw / 2, body_bottom], fill=BODY, outline=TEXT)
    # spring as a zigzag beside a damper line
    n_coils = 8
    xs = [cx - 25 + (8 if k % 2 else -8) for k in range(2 * n_coils + 1)]
    ys = np.linspace(wy, body_bottom, len(xs))
    draw.line(list(zip(xs, ys)), fill=SPRING, width=2)
    draw.line([cx + 25, wy, cx + 25, body_bottom], fill=SPRING, width=4)
    if force > 0:
        tip = py(z_us)
        length = min(force / 10.0, HEIGHT * 0.4)
        draw.line([cx + r * scale + 15, tip, cx + r * scale + 15, tip - length], fill=FORCE, width=4)
        draw.polygon(
            [
                (cx + r * scale + 7, tip - length + 10),
                (cx + r * scale + 23, tip - length + 10),
                (cx + r * scale + 15, tip - length),
            ],
            fill=FORCE,
        )
    draw.text((8, 8), f"t = {t:5.2f} s   stage: {stage}", fill=TEXT)
    draw.text((8, 22), f"soil force {force:7.1f} N   rut {rut * 1000:5.1f} mm", fill=TEXT)
    draw.text((8, 36), f"wheel depth {z_us * 1000:6.1f} mm", fill=TEXT)
    return np.asarray(img, dtype=np.uint8)
