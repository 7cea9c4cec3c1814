//! ParaView output: one VTK UnstructuredGrid (.vtu) file per snapshot, particles as
//! vertex cells, and a .pvd collection that lists them with their times.

use crate::scene::Field;
use crate::state::State;
use std::io::Write;
use std::path::Path;

/// Values of one snapshot field per particle, or None when its stage does not run.
pub fn field_values(state: &State, field: Field) -> Option<(usize, Vec<f32>)> {
    let n = state.len();
    let pick = |v: &Vec<f64>| (!v.is_empty()).then(|| (1, v.iter().map(|x| *x as f32).collect()));
    match field {
        Field::Velocity => Some((2, state.velocity.iter().flat_map(|u| [u[0] as f32, u[1] as f32]).collect())),
        Field::Speed => Some((1, state.velocity.iter().map(|u| (u[0].hypot(u[1])) as f32).collect())),
        Field::Pressure => pick(&state.pressure),
        Field::NumberDensity => pick(&state.number_density),
        Field::StrainRate => pick(&state.strain_rate),
        Field::InertialNumber => pick(&state.inertial_number),
        Field::Friction => pick(&state.friction),
        Field::Viscosity => pick(&state.viscosity),
    }
    .filter(|(c, v): &(usize, Vec<f32>)| v.len() == n * c)
}

/// Name of a field in VTU files and frames, with its unit.
pub fn field_name(field: Field) -> &'static str {
    match field {
        Field::Velocity => "velocity_m_s",
        Field::Speed => "speed_m_s",
        Field::Pressure => "pressure_pa",
        Field::NumberDensity => "number_density",
        Field::StrainRate => "strain_rate_1_s",
        Field::InertialNumber => "inertial_number",
        Field::Friction => "friction_mu",
        Field::Viscosity => "viscosity_pa_s",
    }
}

/// Writes one snapshot as an ASCII VTU file, streamed (no copy of the text in memory).
pub fn write_vtu(path: &Path, state: &State, fields: &[Field]) -> std::io::Result<()> {
    let n = state.len();
    let mut s = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(path)?);
    s.write_all(b"<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n")?;
    writeln!(s, "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">")?;
    s.write_all(b"<PointData>\n")?;
    s.write_all(b"<DataArray type=\"UInt8\" Name=\"kind\" format=\"ascii\">\n")?;
    for k in &state.kind {
        write!(s, "{} ", *k as u8)?;
    }
    s.write_all(b"\n</DataArray>\n")?;
    // The particle's index at discretisation: material particles are reordered by cell
    // during a run, so the same particle is the same id in every snapshot.
    s.write_all(b"<DataArray type=\"UInt32\" Name=\"id\" format=\"ascii\">\n")?;
    for id in &state.id {
        write!(s, "{id} ")?;
    }
    s.write_all(b"\n</DataArray>\n")?;
    for &f in fields {
        if let Some((components, values)) = field_values(state, f) {
            let vtk_components = if components == 2 { 3 } else { 1 };
            writeln!(
                s,
                "<DataArray type=\"Float32\" Name=\"{}\" NumberOfComponents=\"{vtk_components}\" format=\"ascii\">",
                field_name(f)
            )?;
            for (i, v) in values.iter().enumerate() {
                write!(s, "{v} ")?;
                if components == 2 && i % 2 == 1 {
                    s.write_all(b"0 ")?;
                }
            }
            s.write_all(b"\n</DataArray>\n")?;
        }
    }
    s.write_all(b"</PointData>\n<Points>\n<DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">\n")?;
    for p in &state.position {
        write!(s, "{} {} 0 ", p[0] as f32, p[1] as f32)?;
    }
    s.write_all(
        b"\n</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n",
    )?;
    for i in 0..n {
        write!(s, "{i} ")?;
    }
    s.write_all(b"\n</DataArray>\n<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n")?;
    for i in 1..=n {
        write!(s, "{i} ")?;
    }
    s.write_all(b"\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n")?;
    for _ in 0..n {
        s.write_all(b"1 ")?;
    }
    s.write_all(b"\n</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n")?;
    s.flush()
}

/// Writes the .pvd collection listing snapshot files (relative paths) and their times.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n",
    );
    for (t, file) in entries {
        let _ = writeln!(s, "<DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{file}\"/>");
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    std::fs::write(path, s)
}
