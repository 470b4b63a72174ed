//! Output: `summary.json`, the pulsatile time series (CSV), wall data (CSV) and the fields as a
//! VTK XML unstructured grid (`.vtu`, ASCII, quadratic triangles — meshio reads it as
//! `triangle6`). Points are (z, r, 0) so x is the vessel axis; point data: `velocity`
//! (u_z, u_r, 0) [m/s], `pressure` [Pa], `viscosity` [Pa·s], `shear_rate` [1/s].

use super::model::LesionModel;
use super::summary::{Summary, TimeSample};
use std::fmt::Write as _;
use std::path::Path;

/// Writes the fields of the unknowns `x` as a `.vtu` file.
pub fn write_vtu(path: &Path, model: &LesionModel, x: &[f64]) -> std::io::Result<()> {
    std::fs::write(path, vtu_string(model, x))
}

/// The `.vtu` document of the fields of `x`.
pub fn vtu_string(model: &LesionModel, x: &[f64]) -> String {
    let m = &model.mesh;
    let nn = m.nodes.len();
    let ne = m.elements.len();
    let p = model.nodal_pressure(x);
    let (mu, gam) = model.nodal_viscosity(x);
    let mut s = String::with_capacity(nn * 120 + ne * 60);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{nn}\" NumberOfCells=\"{ne}\">");
    s.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    for n in &m.nodes {
        let _ = writeln!(s, "{:e} {:e} 0", n[1], n[0]);
    }
    s.push_str("</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for e in &m.elements {
        let _ = writeln!(s, "{} {} {} {} {} {}", e[0], e[1], e[2], e[5], e[3], e[4]);
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 1..=ne {
        let _ = write!(s, "{} ", 6 * k);
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..ne {
        s.push_str("22 ");
    }
    s.push_str("\n</DataArray>\n</Cells>\n<PointData Scalars=\"pressure\" Vectors=\"velocity\">\n");
    s.push_str("<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for n in 0..nn {
        let _ = writeln!(s, "{:e} {:e} 0", x[2 * n + 1], x[2 * n]);
    }
    s.push_str("</DataArray>\n");
    for (name, data) in [("pressure", &p), ("viscosity", &mu), ("shear_rate", &gam)] {
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
        );
        for v in data.iter() {
            let _ = writeln!(s, "{v:e}");
        }
        s.push_str("</DataArray>\n");
    }
    s.push_str("</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

/// Writes `summary.json`.
pub fn write_summary(path: &Path, summary: &Summary) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(summary).map_err(std::io::Error::other)?;
    std::fs::write(path, text + "\n")
}

/// Writes the pulsatile time series as CSV (SI units in the header).
pub fn write_series(path: &Path, series: &[TimeSample]) -> std::io::Result<()> {
    let mut s =
        String::from("t_s,q_m3_s,p_in_pa,p_out_pa,dp_pa,p_probe_pa,wss_max_pa,newton_iterations\n");
    for r in series {
        let _ = writeln!(
            s,
            "{},{:e},{},{},{},{},{},{}",
            r.t, r.q, r.p_in, r.p_out, r.dp, r.p_probe, r.wss_max, r.iterations
        );
    }
    std::fs::write(path, s)
}

/// Writes the wall data as CSV: z [m], R [m], WSS [Pa].
pub fn write_wall(path: &Path, model: &LesionModel, x: &[f64]) -> std::io::Result<()> {
    let mut s = String::from("z_m,r_m,wss_pa\n");
    for (z, w, r) in model.wall_shear(x) {
        let _ = writeln!(s, "{z:e},{r:e},{w:e}");
    }
    std::fs::write(path, s)
}
