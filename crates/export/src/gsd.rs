//! GSD (version 2.0 of the file layer) with the HOOMD schema (1.4): one frame, what OVITO and the `gsd`
//! Python package read.
//!
//! Rods: `particles/position`, `particles/orientation` (`w x y z`), `particles/typeid`, `particles/types`,
//! `particles/diameter`, `particles/mass` and `particles/type_shapes`, each type a `ConvexPolyhedron` of two
//! vertices `(0, 0, -l/2)`, `(0, 0, l/2)` with rounding radius `d/2`: exactly a spherocylinder, which OVITO
//! draws. The cell is `configuration/box = [Lx, Ly, Lz, xy, xz, yz]` with `xy = tilt / Ly` (see [`Frame`]).
//! The contact network is the bonds (`bonds/group`: the pairs `i, j`, one bond type `contact`), with
//! per-contact values under `log/bonds/`: `contact_point`, `normal`, `overlap`, `normal_force`,
//! `tangential_force`, `sliding`, `end`, `spring` (the tangential spring of the contact history, zero
//! without one; OVITO shows them as bond properties). Run values: `log/strain`,
//! `log/time`. The schema's standard chunks are `float32` as HOOMD writes them; the `log/` values are
//! `float64`. Layout of the file layer (gsd's `gsd.h`): a 256-byte header, the chunks' data, the index
//! (32-byte entries sorted by frame, then name id), and the list of names (NUL-terminated).

use crate::quaternion;
use crate::{ExportError, Frame, Result, RodType};
use rodpack_engine::contact_network::ContactRecord;
use rodpack_engine::vec3::{Real, Vec3};
use std::collections::BTreeMap;

const MAGIC: u64 = 0x65DF_65DF_65DF_65DF;

/// Whether `bytes` begin as a GSD file does (its magic number).
pub fn is_gsd(bytes: &[u8]) -> bool {
    bytes.starts_with(&MAGIC.to_le_bytes())
}
const HEADER_SIZE: usize = 256;
const INDEX_ENTRY_SIZE: usize = 32;
const NAME_BLOCK: usize = 64;

fn version(major: u32, minor: u32) -> u32 {
    (major << 16) | minor
}

/// The element types of the file layer.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    U8 = 1,
    U32 = 3,
    U64 = 4,
    I8 = 5,
    F32 = 9,
    F64 = 10,
}

impl Kind {
    fn size(self) -> usize {
        match self {
            Kind::U8 | Kind::I8 => 1,
            Kind::U32 | Kind::F32 => 4,
            Kind::U64 | Kind::F64 => 8,
        }
    }

    fn of(code: u8) -> Option<Kind> {
        [Kind::U8, Kind::U32, Kind::U64, Kind::I8, Kind::F32, Kind::F64].into_iter().find(|k| *k as u8 == code)
    }
}

/// One chunk: `n x m` elements, little-endian.
struct Chunk {
    name: String,
    kind: Kind,
    n: u64,
    m: u32,
    bytes: Vec<u8>,
}

fn f32s(name: &str, m: u32, values: impl IntoIterator<Item = Real>) -> Chunk {
    let bytes: Vec<u8> = values.into_iter().flat_map(|v| (v as f32).to_le_bytes()).collect();
    Chunk { name: name.into(), kind: Kind::F32, n: (bytes.len() / 4 / m as usize) as u64, m, bytes }
}

fn f64s(name: &str, m: u32, values: impl IntoIterator<Item = Real>) -> Chunk {
    let bytes: Vec<u8> = values.into_iter().flat_map(|v| v.to_le_bytes()).collect();
    Chunk { name: name.into(), kind: Kind::F64, n: (bytes.len() / 8 / m as usize) as u64, m, bytes }
}

fn u32s(name: &str, m: u32, values: impl IntoIterator<Item = u32>) -> Chunk {
    let bytes: Vec<u8> = values.into_iter().flat_map(|v| v.to_le_bytes()).collect();
    Chunk { name: name.into(), kind: Kind::U32, n: (bytes.len() / 4 / m as usize) as u64, m, bytes }
}

fn flags(name: &str, values: impl IntoIterator<Item = bool>) -> Chunk {
    let bytes: Vec<u8> = values.into_iter().map(u8::from).collect();
    Chunk { name: name.into(), kind: Kind::U8, n: bytes.len() as u64, m: 1, bytes }
}

/// Strings as HOOMD stores them: an `n x m` array of `int8`, each row NUL-padded to the longest plus one.
fn strings(name: &str, values: &[String]) -> Chunk {
    let m = values.iter().map(String::len).max().unwrap_or(0) + 1;
    let mut bytes = vec![0u8; values.len() * m];
    for (k, s) in values.iter().enumerate() {
        bytes[k * m..k * m + s.len()].copy_from_slice(s.as_bytes());
    }
    Chunk { name: name.into(), kind: Kind::I8, n: values.len() as u64, m: m as u32, bytes }
}

fn vectors(v: &[Vec3]) -> impl Iterator<Item = Real> + '_ {
    v.iter().flat_map(|p| [p.x, p.y, p.z])
}

/// The spherocylinder of a type as HOOMD's shape description (JSON).
fn type_shape(t: &RodType) -> String {
    let h = 0.5 * t.length;
    format!(
        "{{\"type\": \"ConvexPolyhedron\", \"rounding_radius\": {:?}, \"vertices\": [[0.0, 0.0, {:?}], [0.0, 0.0, {:?}]]}}",
        0.5 * t.diameter,
        -h,
        h
    )
}

fn chunks(frame: &Frame) -> Vec<Chunk> {
    let n = frame.positions.len();
    let names: Vec<String> = frame.types.iter().map(|t| t.name.clone()).collect();
    let shapes: Vec<String> = frame.types.iter().map(type_shape).collect();
    let e = frame.edges;
    let c = &frame.contacts;
    let mut out = vec![
        Chunk { name: "configuration/step".into(), kind: Kind::U64, n: 1, m: 1, bytes: frame.step.to_le_bytes().to_vec() },
        Chunk { name: "configuration/dimensions".into(), kind: Kind::U8, n: 1, m: 1, bytes: vec![3] },
        f32s("configuration/box", 1, [e.x, e.y, e.z, frame.tilt / e.y, 0.0, 0.0]),
        u32s("particles/N", 1, [n as u32]),
        strings("particles/types", &names),
        u32s("particles/typeid", 1, frame.type_ids.iter().copied()),
        f32s("particles/mass", 1, frame.masses.iter().copied()),
        f32s("particles/diameter", 1, frame.type_ids.iter().map(|&k| frame.types[k as usize].diameter)),
        f32s("particles/position", 3, vectors(&frame.positions)),
        f32s("particles/orientation", 4, frame.orientations().into_iter().flatten()),
        strings("particles/type_shapes", &shapes),
        u32s("bonds/N", 1, [c.len() as u32]),
        strings("bonds/types", &["contact".to_string()]),
        f64s("log/strain", 1, [frame.strain]),
        f64s("log/time", 1, [frame.time]),
    ];
    if !c.is_empty() {
        out.extend([
            u32s("bonds/typeid", 1, c.iter().map(|_| 0)),
            u32s("bonds/group", 2, c.iter().flat_map(|c| [c.i, c.j])),
            f64s("log/bonds/contact_point", 3, c.iter().flat_map(|c| [c.point.x, c.point.y, c.point.z])),
            f64s("log/bonds/normal", 3, c.iter().flat_map(|c| [c.normal.x, c.normal.y, c.normal.z])),
            f64s("log/bonds/overlap", 1, c.iter().map(|c| c.overlap)),
            f64s("log/bonds/normal_force", 3, c.iter().flat_map(|c| [c.normal_force.x, c.normal_force.y, c.normal_force.z])),
            f64s(
                "log/bonds/tangential_force",
                3,
                c.iter().flat_map(|c| [c.tangential_force.x, c.tangential_force.y, c.tangential_force.z]),
            ),
            flags("log/bonds/sliding", c.iter().map(|c| c.sliding)),
            flags("log/bonds/end", c.iter().map(|c| c.is_end)),
            f64s("log/bonds/spring", 3, c.iter().flat_map(|c| [c.spring.x, c.spring.y, c.spring.z])),
        ]);
    }
    out
}

fn name_field(s: &str, size: usize) -> Vec<u8> {
    let mut b = vec![0u8; size];
    let s = &s.as_bytes()[..s.len().min(size - 1)];
    b[..s.len()].copy_from_slice(s);
    b
}

/// The whole file for `frame`, `application` naming the writer (at most 63 bytes are kept).
pub fn to_bytes(frame: &Frame, application: &str) -> Vec<u8> {
    let chunks = chunks(frame);
    let mut data = Vec::new();
    let mut index = Vec::new();
    let mut names = Vec::new();
    // the name ids are the chunks' order; one frame, so the index is sorted by (frame, id) as written
    for (id, c) in chunks.iter().enumerate() {
        let location = (HEADER_SIZE + data.len()) as i64;
        data.extend_from_slice(&c.bytes);
        index.extend_from_slice(&0u64.to_le_bytes());
        index.extend_from_slice(&c.n.to_le_bytes());
        index.extend_from_slice(&location.to_le_bytes());
        index.extend_from_slice(&c.m.to_le_bytes());
        index.extend_from_slice(&(id as u16).to_le_bytes());
        index.extend_from_slice(&[c.kind as u8, 0]);
        names.extend_from_slice(c.name.as_bytes());
        names.push(0);
    }
    // one spare index entry (location 0 ends the index) and at least one NUL after the last name
    let index_entries = chunks.len() + 1;
    index.resize(index_entries * INDEX_ENTRY_SIZE, 0);
    let name_entries = names.len() / NAME_BLOCK + 1;
    names.resize(name_entries * NAME_BLOCK, 0);
    let index_location = (HEADER_SIZE + data.len()) as u64;
    let namelist_location = index_location + index.len() as u64;
    let mut file = Vec::with_capacity(namelist_location as usize + names.len());
    file.extend_from_slice(&MAGIC.to_le_bytes());
    file.extend_from_slice(&index_location.to_le_bytes());
    file.extend_from_slice(&(index_entries as u64).to_le_bytes());
    file.extend_from_slice(&namelist_location.to_le_bytes());
    file.extend_from_slice(&(name_entries as u64).to_le_bytes());
    file.extend_from_slice(&version(1, 4).to_le_bytes());
    file.extend_from_slice(&version(2, 0).to_le_bytes());
    file.extend_from_slice(&name_field(application, 64));
    file.extend_from_slice(&name_field("hoomd", 64));
    file.extend_from_slice(&[0u8; 80]);
    debug_assert_eq!(file.len(), HEADER_SIZE);
    file.extend_from_slice(&data);
    file.extend_from_slice(&index);
    file.extend_from_slice(&names);
    file
}

fn bad(message: impl Into<String>) -> ExportError {
    ExportError::Format(message.into())
}

fn u64_at(b: &[u8], at: usize) -> Result<u64> {
    b.get(at..at + 8).map(|s| u64::from_le_bytes(s.try_into().expect("8 bytes"))).ok_or_else(|| bad("the file ends early"))
}

/// The chunks of frame 0 of a GSD file (version 1 or 2 of the file layer), as `f64` values with their
/// `(n, m)` shape. Reads what [`to_bytes`] writes and what HOOMD and `gsd` write for a first frame.
pub fn read_chunks(b: &[u8]) -> Result<BTreeMap<String, (Vec<f64>, u64, u32)>> {
    if b.len() < HEADER_SIZE || u64_at(b, 0)? != MAGIC {
        return Err(bad("not a GSD file (no GSD magic number at its start)"));
    }
    let (index_location, index_entries) = (u64_at(b, 8)? as usize, u64_at(b, 16)? as usize);
    let (names_location, name_entries) = (u64_at(b, 24)? as usize, u64_at(b, 32)? as usize);
    let gsd_version = u32::from_le_bytes(b[44..48].try_into().expect("4 bytes"));
    let names_block =
        b.get(names_location..names_location + name_entries * NAME_BLOCK).ok_or_else(|| bad("the name list lies past the end"))?;
    let names: Vec<String> = if gsd_version < version(2, 0) {
        names_block.chunks(NAME_BLOCK).map(|c| String::from_utf8_lossy(c.split(|&x| x == 0).next().unwrap_or(&[])).into_owned()).collect()
    } else {
        names_block.split(|&x| x == 0).map(|s| String::from_utf8_lossy(s).into_owned()).collect()
    };
    let names: Vec<String> = names.into_iter().take_while(|s| !s.is_empty()).collect();
    let mut out = BTreeMap::new();
    for k in 0..index_entries {
        let e = index_location + k * INDEX_ENTRY_SIZE;
        let entry = b.get(e..e + INDEX_ENTRY_SIZE).ok_or_else(|| bad("the index lies past the end"))?;
        let (frame, n, location) = (u64_at(entry, 0)?, u64_at(entry, 8)?, u64_at(entry, 16)? as usize);
        let m = u32::from_le_bytes(entry[24..28].try_into().expect("4 bytes"));
        let (id, code) = (u16::from_le_bytes([entry[28], entry[29]]) as usize, entry[30]);
        if location == 0 || frame > 0 {
            break;
        }
        let kind = Kind::of(code).ok_or_else(|| bad(format!("index entry {k}: element type {code} is not read here")))?;
        let name = names.get(id).ok_or_else(|| bad(format!("index entry {k}: name id {id} is not in the name list")))?;
        let size = kind.size();
        let bytes = b.get(location..location + n as usize * m as usize * size).ok_or_else(|| bad(format!("{name}: data past the end")))?;
        let values = bytes
            .chunks(size)
            .map(|s| match kind {
                Kind::U8 => s[0] as f64,
                Kind::I8 => s[0] as i8 as f64,
                Kind::U32 => u32::from_le_bytes(s.try_into().expect("4 bytes")) as f64,
                Kind::U64 => u64::from_le_bytes(s.try_into().expect("8 bytes")) as f64,
                Kind::F32 => f32::from_le_bytes(s.try_into().expect("4 bytes")) as f64,
                Kind::F64 => f64::from_le_bytes(s.try_into().expect("8 bytes")),
            })
            .collect();
        out.insert(name.clone(), (values, n, m));
    }
    Ok(out)
}

/// The rows of a HOOMD string chunk.
fn chunk_strings(values: &[f64], m: u32) -> Vec<String> {
    values.chunks(m as usize).map(|row| row.iter().take_while(|&&c| c != 0.0).map(|&c| c as u8 as char).collect()).collect()
}

/// Frame 0 of a GSD file written by [`to_bytes`] (or by HOOMD, for spherocylinder types described as
/// two-vertex rounded polyhedra along `z`): positions and orientations at `float32` precision.
pub fn read_frame(b: &[u8]) -> Result<Frame> {
    let c = read_chunks(b)?;
    let get = |name: &str| c.get(name).ok_or_else(|| bad(format!("no {name} chunk")));
    let bx = &get("configuration/box")?.0;
    let edges = Vec3::new(bx[0], bx[1], bx[2]);
    if bx[4] != 0.0 || bx[5] != 0.0 {
        return Err(bad("the box has xz or yz tilt: only the Lees-Edwards tilt xy is read"));
    }
    let tilt = bx[3] * edges.y;
    let (types, m) = get("particles/types").map(|(v, _, m)| (v, *m))?;
    let names = chunk_strings(types, m);
    let (shapes, m) = get("particles/type_shapes").map(|(v, _, m)| (v, *m))?;
    let types = names
        .into_iter()
        .zip(chunk_strings(shapes, m))
        .map(|(name, shape)| {
            let number = |key: &str| -> Option<Real> {
                let at = shape.find(key)? + key.len();
                let rest = shape[at..].trim_start_matches([' ', ':', '"']);
                rest[..rest.find([',', '}']).unwrap_or(rest.len())].trim().parse().ok()
            };
            let radius = number("\"rounding_radius\"").ok_or_else(|| bad(format!("type {name}: no rounding_radius in {shape}")))?;
            let vertices = &shape[shape.find("\"vertices\"").ok_or_else(|| bad(format!("type {name}: no vertices")))?..];
            let z: Vec<Real> =
                vertices.split(']').filter_map(|v| v.rsplit(',').next().and_then(|w| w.trim().parse::<Real>().ok())).collect();
            let length = z.iter().cloned().fold(0.0, Real::max) - z.iter().cloned().fold(0.0, Real::min);
            Ok(RodType { name, diameter: 2.0 * radius, length })
        })
        .collect::<Result<Vec<_>>>()?;
    let triples = |v: &[f64]| v.chunks(3).map(|p| Vec3::new(p[0], p[1], p[2])).collect::<Vec<_>>();
    let positions = triples(&get("particles/position")?.0);
    let axes = get("particles/orientation")?.0.chunks(4).map(|q| quaternion::axis([q[0], q[1], q[2], q[3]]).normalized()).collect();
    let n = positions.len();
    let type_ids = c.get("particles/typeid").map(|v| v.0.iter().map(|&t| t as u32).collect()).unwrap_or_else(|| vec![0; n]);
    let masses = c.get("particles/mass").map(|v| v.0.clone()).unwrap_or_else(|| vec![1.0; n]);
    let scalar = |name: &str| c.get(name).map(|v| v.0[0]);
    let mut contacts = Vec::new();
    if let Some((group, _, _)) = c.get("bonds/group") {
        let log = |name: &str| c.get(&format!("log/bonds/{name}")).map(|v| v.0.clone()).unwrap_or_default();
        let (point, normal, overlap) = (triples(&log("contact_point")), triples(&log("normal")), log("overlap"));
        let (fn_, ft) = (triples(&log("normal_force")), triples(&log("tangential_force")));
        let (sliding, end, spring) = (log("sliding"), log("end"), triples(&log("spring")));
        for (k, pair) in group.chunks(2).enumerate() {
            let or_zero = |v: &Vec<Vec3>| v.get(k).copied().unwrap_or(Vec3::ZERO);
            contacts.push(ContactRecord {
                i: pair[0] as u32,
                j: pair[1] as u32,
                point: or_zero(&point),
                normal: or_zero(&normal),
                overlap: overlap.get(k).copied().unwrap_or(Real::NAN),
                normal_force: or_zero(&fn_),
                tangential_force: or_zero(&ft),
                sliding: sliding.get(k).is_some_and(|&s| s != 0.0),
                is_end: end.get(k).is_some_and(|&s| s != 0.0),
                spring: or_zero(&spring),
            });
        }
    }
    Ok(Frame {
        edges,
        tilt,
        strain: scalar("log/strain").unwrap_or(tilt / edges.y),
        time: scalar("log/time").unwrap_or(0.0),
        step: scalar("configuration/step").unwrap_or(0.0) as u64,
        positions,
        axes,
        types,
        type_ids,
        masses,
        contacts,
    })
}
