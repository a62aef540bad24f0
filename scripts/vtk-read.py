#!/usr/bin/env python3
"""Reads a `grainlab run --vtk DIR` series with meshio (an independent reader of VTK's XML
formats) and prints it as one JSON object: for each collection (grains, contacts, walls) its
frames' times and files, and for each frame the points, the cells by type, and every point and
cell array as flat lists. Used by the test suite to check the series against grainlab's world.

usage: vtk-read.py DIR
"""
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio


def frame(path):
    m = meshio.read(path)
    cells = {}
    for block in m.cells:
        cells.setdefault(block.type, []).extend(block.data.tolist())
    cell_data = {}
    for name, blocks in m.cell_data.items():
        cell_data[name] = [x for b in blocks for x in b.reshape(len(b), -1).tolist()]
    return {
        "points": m.points.tolist(),
        "cells": cells,
        "point_data": {k: v.reshape(len(v), -1).tolist() for k, v in m.point_data.items()},
        "cell_data": cell_data,
    }


def main():
    d = Path(sys.argv[1])
    out = {}
    for kind in ("grains", "contacts", "walls"):
        root = ET.parse(d / f"{kind}.pvd").getroot()
        sets = root.find("Collection").findall("DataSet")
        out[kind] = [
            {"time": float(s.get("timestep")), "file": s.get("file"), **frame(d / s.get("file"))} for s in sets
        ]
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
