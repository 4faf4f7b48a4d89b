"""XDMF sidecars: XML descriptions that let ParaView and VisIt read our HDF5 particle snapshots
and NetCDF-4 (HDF5) grid files where they lie, with no copy of the data (XDMF 2,
https://www.xdmf.org/index.php/XDMF_Model_and_Format).

  * particles: a Polyvertex grid, position as XYZ geometry, every other per-particle dataset
    an attribute (vectors as Vector), each with its units in an Information element; <Time>
    the snapshot's time.
  * grid files: a spatial collection with one 3DCoRectMesh per level, origin and spacing of its
    first interior point, every field read through a HyperSlab that leaves the ghosts out.
    XDMF takes arrays with x varying fastest, which grid format version 2 stores.
  * temporal collections of several of them, for tools that open one file as a time series.
The elements are built here from descriptions the file modules give (stages.io.particle_file,
stages.io.grid_file); every sidecar is written atomically and names its data file relatively.
"""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from stages.io.common import UNITS, atomic_output

_NUMBER = {"f": "Float", "i": "Int", "u": "UInt", "b": "Char"}


def _data_item(parent, target, dims, dtype):
    item = ET.SubElement(parent, "DataItem", Dimensions=" ".join(map(str, dims)),
                         NumberType=_NUMBER[np.dtype(dtype).kind],
                         Precision=str(np.dtype(dtype).itemsize), Format="HDF")
    item.text = target
    return item


def _attribute(grid, name, kind, units):
    a = ET.SubElement(grid, "Attribute", Name=name, AttributeType=kind, Center="Node")
    ET.SubElement(a, "Information", Name="units", Value=units)
    return a


def particles_element(filename, name, time, datasets, units):
    """The Grid of a particle file `filename`: datasets {name: (shape, dtype)}, units {name:
    text} (code units where a field has none)."""
    n = datasets["position"][0][0]
    grid = ET.Element("Grid", Name=name, GridType="Uniform")
    ET.SubElement(grid, "Time", Value=repr(float(time)))
    ET.SubElement(grid, "Topology", TopologyType="Polyvertex", NumberOfElements=str(n))
    geometry = ET.SubElement(grid, "Geometry", GeometryType="XYZ")
    for field, (shape, dtype) in datasets.items():
        if field == "position":
            _data_item(geometry, f"{filename}:/position", shape, dtype)
        elif shape[:1] == (n,) and len(shape) <= 2:  # per-particle; (N, 3) are vectors
            kind = "Vector" if shape[1:] == (3,) else "Scalar"
            a = _attribute(grid, field, kind, units.get(field, UNITS))
            _data_item(a, f"{filename}:/{field}", shape, dtype)
    return grid


def levels_element(filename, name, time, layout, dtypes):
    """The spatial collection of a grid file `filename` (stored (z, y, x)): one uniform grid
    per level of `layout` without its ghosts; dtypes {field: dtype}; time None if it has
    none."""
    collection = ET.Element("Grid", Name=name, GridType="Collection", CollectionType="Spatial")
    if time is not None:
        ET.SubElement(collection, "Time", Value=repr(float(time)))
    g = layout.ghost
    full = layout.shape[::-1]  # as stored: z, y, x
    count = [n - 2 * g for n in full]
    for level in range(layout.levels):
        grid = ET.SubElement(collection, "Grid", Name=f"level_{level:02d}", GridType="Uniform")
        ET.SubElement(grid, "Topology", TopologyType="3DCoRectMesh",
                      Dimensions=" ".join(map(str, count)))
        geometry = ET.SubElement(grid, "Geometry", GeometryType="ORIGIN_DXDYDZ")
        first = layout.origin(level) + g * layout.dx(level)  # first interior point (x, y, z)
        for values in (first[::-1], np.full(3, layout.dx(level))):  # XDMF lists z, y, x
            item = ET.SubElement(geometry, "DataItem", Dimensions="3", NumberType="Float",
                                 Precision="8", Format="XML")
            item.text = " ".join(repr(float(v)) for v in values)
        for field, dtype in dtypes.items():
            a = _attribute(grid, field, "Scalar", UNITS)
            slab = ET.SubElement(a, "DataItem", ItemType="HyperSlab",
                                 Dimensions=" ".join(map(str, count)), Type="HyperSlab")
            select = ET.SubElement(slab, "DataItem", Dimensions="3 3", Format="XML")
            select.text = f"{g} {g} {g}  1 1 1  {' '.join(map(str, count))}"
            _data_item(slab, f"{filename}:/level_{level:02d}/{field}", full, dtype)
    return collection


def write_xdmf(path, grids, temporal=False):
    """An XDMF file holding `grids` (elements above), as a temporal collection if asked."""
    root = ET.Element("Xdmf", Version="2.0")
    domain = ET.SubElement(root, "Domain")
    ET.SubElement(domain, "Information", Name="units", Value=UNITS)
    parent = domain
    if temporal:
        parent = ET.SubElement(domain, "Grid", Name=Path(path).stem, GridType="Collection",
                               CollectionType="Temporal")
    parent.extend(grids)
    ET.indent(root)
    text = '<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n'
    text += ET.tostring(root, encoding="unicode") + "\n"
    with atomic_output(path) as tmp:
        tmp.write_text(text)
