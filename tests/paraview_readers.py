"""furrow tests — ParaView's readers read what `furrow run` writes (issue 14 item 12).

VTK's own XML readers, from Debian's python3-vtk9 (the readers ParaView uses for these files), read
fields.vti (vtkXMLImageDataReader) and every snapshots/particles_*.vtp (vtkXMLPolyDataReader) with the
arrays, sizes and values furrow wrote; snapshots/particles.pvd (ParaView's collection format, read by
ParaView's own vtkPVDReader, which python3-vtk9 does not have) lists exactly those files with their times.

Usage: /usr/bin/python3 paraview_readers.py RUN_FOLDER
"""
import os
import sys
import xml.etree.ElementTree as ElementTree

from vtkmodules.vtkIOXML import vtkXMLImageDataReader, vtkXMLPolyDataReader


def fail(message):
    print("FAIL: " + message)
    sys.exit(1)


def read(reader_class, path):
    reader = reader_class()
    reader.SetFileName(path)
    if not reader.CanReadFile(path):
        fail(path + ": the VTK reader cannot read it")
    reader.Update()
    if reader.GetErrorCode() != 0:
        fail(path + ": VTK reader error %d" % reader.GetErrorCode())
    return reader.GetOutput()


def main(folder):
    # The fields: an image of nx x ny cells, with every written field as cell data.
    vti = os.path.join(folder, "fields.vti")
    image = read(vtkXMLImageDataReader, vti)
    cells = image.GetNumberOfCells()
    if cells <= 0:
        fail(vti + ": no cells")
    data = image.GetCellData()
    for name in ["phi", "vx", "vy", "shear_rate", "pressure", "density", "velocity"]:
        array = data.GetArray(name)
        if array is None:
            fail(vti + ": no cell array " + name)
        if array.GetNumberOfTuples() != cells:
            fail(vti + ": %s has %d tuples for %d cells" % (name, array.GetNumberOfTuples(), cells))
    if data.GetArray("velocity").GetNumberOfComponents() != 3:
        fail(vti + ": velocity is not a 3-vector")
    low, high = data.GetArray("phi").GetRange()
    if not (high > 0.3 and low >= 0 and high <= 1):
        fail(vti + ": packing fraction out of [0, 1] or empty: %g to %g" % (low, high))
    print("fields.vti: %d cells, phi up to %.3f" % (cells, high))

    # The snapshots and their collection.
    snapshots = os.path.join(folder, "snapshots")
    files = sorted(f for f in os.listdir(snapshots) if f.startswith("particles_") and f.endswith(".vtp"))
    if len(files) < 2:
        fail(snapshots + ": fewer than 2 snapshots")
    times = {}
    for name in files:
        poly = read(vtkXMLPolyDataReader, os.path.join(snapshots, name))
        points = poly.GetNumberOfPoints()
        if points <= 0 or poly.GetNumberOfVerts() != points:
            fail(name + ": %d points, %d verts" % (points, poly.GetNumberOfVerts()))
        radius = poly.GetPointData().GetArray("radius")
        if radius is None or radius.GetNumberOfTuples() != points or radius.GetRange()[0] <= 0:
            fail(name + ": radius array missing, of the wrong length or not positive")
        for array in ["velocity", "spin", "contact_count", "id", "kind"]:
            if poly.GetPointData().GetArray(array) is None:
                fail(name + ": no point array " + array)
        kinds = {int(poly.GetPointData().GetArray("kind").GetValue(k)) for k in range(points)}
        if kinds - {0, 1, 2} or 0 not in kinds:
            fail(name + ": kinds %s (0 grain, 1 floor grain, 2 plow disk)" % sorted(kinds))
        time = poly.GetFieldData().GetArray("TIME")
        if time is None:
            fail(name + ": no TIME field data")
        times[name] = time.GetValue(0)
    collection = ElementTree.parse(os.path.join(snapshots, "particles.pvd")).getroot()
    if collection.get("type") != "Collection":
        fail("particles.pvd: not a VTK collection")
    listed = [(d.get("file"), float(d.get("timestep"))) for d in collection.find("Collection")]
    if [f for f, _ in listed] != files:
        fail("particles.pvd lists %s, the folder has %s" % ([f for f, _ in listed], files))
    for name, time in listed:
        if abs(time - times[name]) > 1e-12 * max(1.0, abs(time)):
            fail("particles.pvd: %s at t = %r, its TIME is %r" % (name, time, times[name]))
    print("snapshots: %d .vtp files read, particles.pvd lists them with their times" % len(files))


if __name__ == "__main__":
    main(sys.argv[1])
