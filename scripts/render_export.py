#!/usr/bin/env python3
"""Render an exported GSD file with OVITO's Tachyon renderer (headless): rods drawn as the
spherocylinders of their type_shapes, the contact network as bonds coloured by normal force.

Usage: scripts/render_export.py runs/<name>/export/<id>.gsd out.png  (pip install ovito)"""
import sys

from ovito.io import import_file
from ovito.modifiers import ColorCodingModifier
from ovito.vis import TachyonRenderer, Viewport

source, out = sys.argv[1], sys.argv[2]
pipeline = import_file(source)
data = pipeline.compute()
if data.particles.bonds is not None and data.particles.bonds.count > 0:
    pipeline.modifiers.append(ColorCodingModifier(operate_on="bonds", property="normal_force"))
    data = pipeline.compute()
    data.particles.bonds.vis.width = 0.15
pipeline.add_to_scene()
viewport = Viewport(type=Viewport.Type.Perspective, camera_dir=(-1, -0.6, -0.8))
viewport.zoom_all()
viewport.render_image(size=(800, 600), filename=out, renderer=TachyonRenderer())
print(out)
