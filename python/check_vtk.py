#!/usr/bin/env python3
"""Opens a `silo export vtk` collection as ParaView's .pvd reader does, at one timestep:
the datasets listed with exactly that timestep (ParaView matches timesteps exactly),
each read with VTK's own XML PolyData reader, and prints each part's points and
polygons:

    python3 python/check_vtk.py OUT/discharge.pvd 0.02
    part 0 <points> <polygons>   (the grains)
    part 1 <points> <polygons>   (the walls)

Fails when the timestep is not in the collection, a part is missing there, a file does
not read, or a frame's TimeValue is not its timestep. (pip's vtk has no .pvd reader of
its own: that is ParaView's, vtkPVDReader.)
"""
import os
import sys
import xml.etree.ElementTree as ET

from vtkmodules.vtkIOXML import vtkXMLPolyDataReader


def main(pvd, t):
    sets = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    here = [d for d in sets if d.get("timestep") == t]
    if not here:
        sys.exit(f"{pvd}: no timestep {t!r}")
    parts = sorted(here, key=lambda d: int(d.get("part")))
    if [d.get("part") for d in parts] != ["0", "1"]:
        sys.exit(f"{pvd}: parts {[d.get('part') for d in parts]} at timestep {t}, expected 0 and 1")
    for d in parts:
        r = vtkXMLPolyDataReader()
        r.SetFileName(os.path.join(os.path.dirname(pvd), d.get("file")))
        r.Update()
        out = r.GetOutput()
        if out is None or out.GetNumberOfPoints() == 0:
            sys.exit(f"{d.get('file')}: no points read")
        tv = out.GetFieldData().GetArray("TimeValue")
        if d.get("part") == "0" and (tv is None or tv.GetValue(0) != float(t)):
            sys.exit(f"{d.get('file')}: TimeValue {tv and tv.GetValue(0)} is not its timestep {t}")
        print(f"part {d.get('part')} {out.GetNumberOfPoints()} {out.GetNumberOfPolys()}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
