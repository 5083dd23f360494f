#!/usr/bin/env python3
"""Reads VTK XML files with VTK's own readers and prints what they hold as JSON.

Usage: python3 tests/vtk_read.py FILE...

FILE may be .vtp (vtkXMLPolyDataReader), .vtr (vtkXMLRectilinearGridReader) or .pvd.
A .pvd is parsed with Python's xml (the pip `vtk` package has no vtkPVDReader) and each
DataSet it lists is opened with the reader for its extension, relative to the .pvd.

Output: one JSON object {FILE: description}. A data set's description has
number_of_points, number_of_cells, cell_types, points (x, y, z triples), point_data and
cell_data ({name: {"components": c, "type": VTK type name, "values": [...]}},
integers exact), and for a rectilinear grid the
x, y, z coordinates and its dimensions. NaN and infinities are written as the strings
"nan", "inf", "-inf" so the output is strict JSON. A .pvd gives {"entries": [{"timestep",
"file", "data"}]}.

Exits with status 2 and a message on stderr if the vtk package is missing.
"""
import json
import math
import os
import sys
import xml.etree.ElementTree as ElementTree

try:
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLRectilinearGridReader
except ImportError as error:  # a clear message, never a silent skip
    sys.stderr.write(
        "vtk_read.py needs Python's vtk package (pip install -r tests/requirements.txt): "
        f"{error}\n"
    )
    sys.exit(2)


def number(x):
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def array_values(array):
    components = array.GetNumberOfComponents()
    count = array.GetNumberOfTuples() * components
    if array.IsIntegral():  # exact integers (a double would round ids above 2^53)
        values = [int(array.GetValue(k)) for k in range(count)]
    else:
        values = [number(array.GetComponent(k // components, k % components)) for k in range(count)]
    return {"components": components, "type": array.GetDataTypeAsString(), "values": values}


def attributes(data):
    return {
        data.GetArrayName(k): array_values(data.GetArray(k))
        for k in range(data.GetNumberOfArrays())
    }


def read_data_set(path):
    extension = os.path.splitext(path)[1]
    readers = {".vtp": vtkXMLPolyDataReader, ".vtr": vtkXMLRectilinearGridReader}
    if extension not in readers:
        raise SystemExit(f"vtk_read.py: unknown extension {extension} of {path}")
    if not os.path.exists(path):
        raise SystemExit(f"vtk_read.py: no file {path}")
    reader = readers[extension]()
    reader.SetFileName(path)
    reader.Update()
    if reader.GetErrorCode() != 0:
        raise SystemExit(f"vtk_read.py: VTK could not read {path}")
    data = reader.GetOutput()
    description = {
        "number_of_points": data.GetNumberOfPoints(),
        "number_of_cells": data.GetNumberOfCells(),
        "cell_types": sorted({data.GetCellType(k) for k in range(data.GetNumberOfCells())}),
        "points": [list(data.GetPoint(k)) for k in range(data.GetNumberOfPoints())],
        "point_data": attributes(data.GetPointData()),
        "cell_data": attributes(data.GetCellData()),
    }
    if extension == ".vtr":
        description["dimensions"] = list(data.GetDimensions())
        description["x"] = array_values(data.GetXCoordinates())["values"]
        description["y"] = array_values(data.GetYCoordinates())["values"]
        description["z"] = array_values(data.GetZCoordinates())["values"]
    return description


def read_collection(path):
    root = ElementTree.parse(path).getroot()
    if root.get("type") != "Collection":
        raise SystemExit(f"vtk_read.py: {path} is not a VTK Collection")
    folder = os.path.dirname(path)
    entries = []
    for data_set in root.iter("DataSet"):
        file = data_set.get("file")
        entries.append(
            {
                "timestep": float(data_set.get("timestep")),
                "file": file,
                "data": read_data_set(os.path.join(folder, file)),
            }
        )
    return {"entries": entries}


def main(paths):
    if not paths:
        raise SystemExit(__doc__)
    result = {}
    for path in paths:
        if path.endswith(".pvd"):
            result[path] = read_collection(path)
        else:
            result[path] = read_data_set(path)
    json.dump(result, sys.stdout, allow_nan=False)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main(sys.argv[1:])
