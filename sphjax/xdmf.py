"""XDMF description of the snapshots in a sphjax HDF5 file, for ParaView and VisIt.

A temporal collection of Polyvertex grids, one per snapshot group, whose data items point into
the .h5 file by its base name (keep the two files side by side). `sphjax.io.write_xdmf`
writes it next to the file.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import h5py
import numpy as np


def _data_item(parent, h5name: str, ds: h5py.Dataset):
    """A DataItem pointing at dataset ``ds`` of file ``h5name``."""
    kind = "Int" if np.issubdtype(ds.dtype, np.integer) else "Float"
    item = ET.SubElement(parent, "DataItem", Dimensions=" ".join(map(str, ds.shape)), NumberType=kind,
                         Precision=str(ds.dtype.itemsize), Format="HDF")
    item.text = f"{h5name}:{ds.name}"


def _xdmf_grid(collection, h5name: str, snap: h5py.Group):
    """One Polyvertex grid for one snapshot group."""
    pos = snap["position"]
    n, dim = pos.shape
    grid = ET.SubElement(collection, "Grid", Name=snap.name.rsplit("/", 1)[-1], GridType="Uniform")
    ET.SubElement(grid, "Time", Value=repr(float(snap.attrs["time"])))
    ET.SubElement(grid, "Topology", TopologyType="Polyvertex", NumberOfElements=str(n), NodesPerElement="1")
    geometry = ET.SubElement(grid, "Geometry", GeometryType="XYZ" if dim == 3 else "XY")
    _data_item(geometry, h5name, pos)
    for name in ("velocity", "density", "pressure", "phase"):
        ds = snap[name]
        attr = ET.SubElement(grid, "Attribute", Name=name, Center="Node",
                             AttributeType="Vector" if ds.ndim == 2 else "Scalar")
        _data_item(attr, h5name, ds)


def describe_snapshots(f: h5py.File, h5name: str) -> str:
    """The XDMF document (text) for the snapshots of the open file ``f``, referenced as ``h5name``."""
    root = ET.Element("Xdmf", Version="2.0")
    domain = ET.SubElement(root, "Domain")
    collection = ET.SubElement(domain, "Grid", Name="particles", GridType="Collection", CollectionType="Temporal")
    for key in sorted(f["snapshots"]):
        _xdmf_grid(collection, h5name, f["snapshots"][key])
    ET.indent(root)
    return '<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n' + ET.tostring(root, encoding="unicode") + "\n"
