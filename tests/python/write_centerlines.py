"""Writes a coronary-like centerline tree as vmtk writes one after vmtkbranchextractor: a VTK XML
PolyData file (vtkXMLPolyDataWriter) with one polyline per (centerline, tract), the point array
MaximumInscribedSphereRadius and the cell arrays CenterlineIds, TractIds, GroupIds and Blanking
(1 on the bifurcation pieces).

The tree (millimetres): a root branch along z, 20 mm, radius 2.0 -> 1.8; a 3 mm bifurcation
piece; the LAD, 50 mm, radius 1.6 -> 1.2, with a cosine lesion of DS (default 0.5) and LENGTH
(default 10 mm) centred 20 mm into it; a diagonal, 30 mm, radius 1.1 -> 0.9. Samples every
0.2 mm.

With --raw, the layout vmtkcenterlines writes before vmtkbranchextractor: one polyline per
centerline, each the whole path from the inlet to its outlet, and no cell arrays.

With --simvascular, the layout of SimVascular's centerlines: one polyline per centerline (the
whole path), the paths' shared points stored once, and the point arrays BranchId (0 root, 1 LAD,
2 diagonal; -1 on the bifurcation points), BifurcationId (0 on the bifurcation points, else -1),
CenterlineId (one 0/1 component per centerline), Path (arc length along the path) and
MaximumInscribedSphereRadius.

usage: write_centerlines.py OUT.vtp [--mode appended|binary|ascii] [--header UInt32|UInt64]
       [--no-compression] [--ds 0.5] [--length 10] [--raw | --simvascular]
"""

import argparse
import math

from vtkmodules.vtkCommonCore import vtkDoubleArray, vtkIntArray, vtkPoints
from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData, vtkPolyLine
from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter


def polyline(start, direction, length, r0, r1, lesion=None, step=0.2):
    """Samples (x, y, z, r) from `start` along the unit `direction`."""
    n = max(2, round(length / step))
    out = []
    for k in range(n + 1):
        s = length * k / n
        r = r0 + (r1 - r0) * s / length
        if lesion is not None:
            c, l, ds = lesion
            if abs(s - c) <= l / 2:
                r *= 1 - ds * 0.5 * (1 + math.cos(2 * math.pi * (s - c) / l))
        out.append(tuple(start[i] + s * direction[i] for i in range(3)) + (r,))
    return out


def unit(v):
    n = math.sqrt(sum(c * c for c in v))
    return tuple(c / n for c in v)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--mode", default="appended", choices=["appended", "binary", "ascii"])
    ap.add_argument("--header", default="UInt32", choices=["UInt32", "UInt64"])
    ap.add_argument("--no-compression", action="store_true")
    ap.add_argument("--ds", type=float, default=0.5)
    ap.add_argument("--length", type=float, default=10.0)
    ap.add_argument("--raw", action="store_true")
    ap.add_argument("--simvascular", action="store_true")
    a = ap.parse_args()

    root = polyline((0, 0, 0), (0, 0, 1), 20.0, 2.0, 1.8)
    bif_end_lad = (0.0, 1.0, 23.0)
    bif_end_diag = (0.0, -1.0, 23.0)
    bif_lad = polyline(root[-1][:3], unit(bif_end_lad), 3.0 * 1.0541, 1.8, 1.6)
    bif_diag = polyline(root[-1][:3], unit((0.0, -1.0, 3.0)), 3.0 * 1.0541, 1.8, 1.1)
    lad_dir = unit((0.0, 0.3, 1.0))
    diag_dir = unit((0.0, -1.0, 1.0))
    lad = polyline(bif_lad[-1][:3], lad_dir, 50.0, 1.6, 1.2, lesion=(20.0, a.length, a.ds))
    diag = polyline(bif_diag[-1][:3], diag_dir, 30.0, 1.1, 0.9)
    del bif_end_lad, bif_end_diag

    # (centerline, tract, group, blanking, samples)
    cells = [
        (0, 0, 0, 0, root),
        (0, 1, 1, 1, bif_lad),
        (0, 2, 2, 0, lad),
        (1, 0, 0, 0, root),
        (1, 1, 1, 1, bif_diag),
        (1, 2, 3, 0, diag),
    ]
    if a.raw:
        # whole paths: the tracts of each centerline joined (their shared end points once)
        paths = {}
        for cl, _, _, _, samples in cells:
            paths.setdefault(cl, [])
            paths[cl].extend(samples[1:] if paths[cl] else samples)
        cells = [(cl, None, None, None, samples) for cl, samples in sorted(paths.items())]
    points = vtkPoints()
    points.SetDataTypeToDouble()
    radius = vtkDoubleArray()
    radius.SetName("MaximumInscribedSphereRadius")
    lines = vtkCellArray()
    if a.simvascular:
        write(a, simvascular(points, radius, lines, root, [(bif_lad, lad), (bif_diag, diag)]))
        return
    arrays = {name: vtkIntArray() for name in ["CenterlineIds", "TractIds", "GroupIds", "Blanking"]}
    for name, arr in arrays.items():
        arr.SetName(name)
    for cl, tract, group, blank, samples in cells:
        line = vtkPolyLine()
        ids = line.GetPointIds()
        ids.SetNumberOfIds(len(samples))
        for k, (x, y, z, r) in enumerate(samples):
            ids.SetId(k, points.InsertNextPoint(x, y, z))
            radius.InsertNextValue(r)
        lines.InsertNextCell(line)
        if not a.raw:
            for name, v in zip(["CenterlineIds", "TractIds", "GroupIds", "Blanking"], [cl, tract, group, blank]):
                arrays[name].InsertNextValue(v)
    poly = vtkPolyData()
    poly.SetPoints(points)
    poly.SetLines(lines)
    poly.GetPointData().AddArray(radius)
    if not a.raw:
        for arr in arrays.values():
            poly.GetCellData().AddArray(arr)
    write(a, poly)


def simvascular(points, radius, lines, root, children):
    """SimVascular's layout: the root's points once, each child's path root + bifurcation piece +
    branch as one polyline, point arrays BranchId, BifurcationId, CenterlineId, Path."""
    branch_id, bif_id, path = vtkIntArray(), vtkIntArray(), vtkDoubleArray()
    cl_id = vtkIntArray()
    cl_id.SetNumberOfComponents(len(children))
    for arr, name in [(branch_id, "BranchId"), (bif_id, "BifurcationId"), (path, "Path"), (cl_id, "CenterlineId")]:
        arr.SetName(name)

    def add(sample, branch, bif, s, member):
        x, y, z, r = sample
        i = points.InsertNextPoint(x, y, z)
        radius.InsertNextValue(r)
        branch_id.InsertNextValue(branch)
        bif_id.InsertNextValue(bif)
        path.InsertNextValue(s)
        cl_id.InsertNextTuple([1 if m else 0 for m in member])
        return i

    def arc(samples):
        out = [0.0]
        for p, q in zip(samples, samples[1:]):
            out.append(out[-1] + math.dist(p[:3], q[:3]))
        return out

    everyone = [True] * len(children)
    root_ids = [add(p, 0, -1, s, everyone) for p, s in zip(root, arc(root))]
    for c, (bif, branch) in enumerate(children):
        member = [k == c for k in range(len(children))]
        tail = bif[1:-1] + branch
        s0 = arc(root)[-1]
        ids = list(root_ids)
        for k, (p, s) in enumerate(zip(tail, arc([root[-1]] + tail)[1:])):
            on_bif = k < len(bif) - 2
            ids.append(add(p, -1 if on_bif else c + 1, 0 if on_bif else -1, s0 + s, member))
        line = vtkPolyLine()
        line.GetPointIds().SetNumberOfIds(len(ids))
        for k, i in enumerate(ids):
            line.GetPointIds().SetId(k, i)
        lines.InsertNextCell(line)
    poly = vtkPolyData()
    poly.SetPoints(points)
    poly.SetLines(lines)
    for arr in [radius, branch_id, bif_id, path, cl_id]:
        poly.GetPointData().AddArray(arr)
    return poly


def write(a, poly):
    w = vtkXMLPolyDataWriter()
    w.SetFileName(a.out)
    w.SetInputData(poly)
    {"appended": w.SetDataModeToAppended, "binary": w.SetDataModeToBinary, "ascii": w.SetDataModeToAscii}[a.mode]()
    if a.mode == "appended":
        w.EncodeAppendedDataOn()
    if a.header == "UInt64":
        w.SetHeaderTypeToUInt64()
    else:
        w.SetHeaderTypeToUInt32()
    if a.no_compression:
        w.SetCompressorTypeToNone()
    else:
        w.SetCompressorTypeToZLib()
    if w.Write() != 1:
        raise SystemExit("vtkXMLPolyDataWriter failed")


if __name__ == "__main__":
    main()
