//! Extended XYZ: one file for the rods, one beside it for the contact network.
//!
//! Rods (`<name>.xyz`): the comment line holds `Lattice` (the cell's edges `a b c`, see [`Frame`]),
//! `Origin` (its corner, `-(a + b + c)/2`), `pbc`, `strain`, `time`, `step` and the
//! `Properties` of the columns: `type` (`d1`, `d1.4`), `pos`, `orientation` (the quaternion in OVITO's order
//! `x y z w`), `aspherical_shape` (`d/2, d/2, l`: OVITO's spherocylinder takes the radius from `x` and the
//! cylinder's length from `z`), `radius`, `length`, `axis` (the exact unit axis) and `mass`. OVITO maps every
//! column to its property of that name; `ase.io.read` gives them as arrays.
//!
//! Contacts (`<name>.contacts.xyz`): one line per touching pair, `pos` being the contact point: `i`, `j`
//! (0-based rods, `i < j`), `normal` (unit, from j towards i), `overlap`, `normal_force` and
//! `tangential_force` (on i; j feels minus their sum), `sliding` and `end` (`T`/`F`). The tangential
//! springs of a frictional state's contact history are not written: where the state has any, the comment
//! line says `springs=dropped` ([`SPRINGS_DROPPED`]), and GSD ([`crate::gsd`]) is the format that keeps them.
//!
//! Numbers are written in the shortest form that reads back to the same `f64`.

use crate::{ExportError, Frame, Result, RodType};
use rodpack_engine::contact_network::ContactRecord;
use rodpack_engine::vec3::{Real, Vec3};
use std::collections::BTreeMap;
use std::io::Write;

const ROD_PROPERTIES: &str = "type:S:1:pos:R:3:orientation:R:4:aspherical_shape:R:3:radius:R:1:length:R:1:axis:R:3:mass:R:1";
const CONTACT_PROPERTIES: &str = "pos:R:3:i:I:1:j:I:1:normal:R:3:overlap:R:1:normal_force:R:3:tangential_force:R:3:sliding:L:1:end:L:1";

fn v(p: Vec3) -> String {
    format!("{:?} {:?} {:?}", p.x, p.y, p.z)
}

fn flag(b: bool) -> &'static str {
    if b {
        "T"
    } else {
        "F"
    }
}

/// The comment line's cell and run keys, then `extra` (more `key=value` pairs, may be empty).
fn header(frame: &Frame, properties: &str, extra: &str) -> String {
    let [a, b, c] = frame.cell();
    let origin = (a + b + c) * -0.5;
    let mut line = format!(
        "Lattice=\"{} {} {}\" Properties={properties} Origin=\"{}\" pbc=\"T T T\" strain={:?} time={:?} step={}",
        v(a),
        v(b),
        v(c),
        v(origin),
        frame.strain,
        frame.time,
        frame.step
    );
    if !extra.is_empty() {
        line.push(' ');
        line.push_str(extra);
    }
    line
}

/// The rods of `frame`.
pub fn write_rods(w: &mut impl Write, frame: &Frame, extra: &str) -> std::io::Result<()> {
    writeln!(w, "{}", frame.positions.len())?;
    writeln!(w, "{}", header(frame, ROD_PROPERTIES, extra))?;
    for (k, (p, q)) in frame.positions.iter().zip(frame.orientations()).enumerate() {
        let t = &frame.types[frame.type_ids[k] as usize];
        let r = 0.5 * t.diameter;
        writeln!(
            w,
            "{} {} {:?} {:?} {:?} {:?} {r:?} {r:?} {:?} {r:?} {:?} {} {:?}",
            t.name,
            v(*p),
            q[1],
            q[2],
            q[3],
            q[0],
            t.length,
            t.length,
            v(frame.axes[k]),
            frame.masses[k]
        )?;
    }
    Ok(())
}

/// The comment-line pair of a contacts file whose state had tangential springs, which this format drops.
pub const SPRINGS_DROPPED: &str = "springs=dropped";

/// The contact network of `frame` (its springs dropped: [`SPRINGS_DROPPED`]).
pub fn write_contacts(w: &mut impl Write, frame: &Frame, extra: &str) -> std::io::Result<()> {
    writeln!(w, "{}", frame.contacts.len())?;
    let extra = if frame.contacts.iter().any(|c| c.spring != Vec3::ZERO) {
        [extra, SPRINGS_DROPPED].iter().filter(|s| !s.is_empty()).copied().collect::<Vec<_>>().join(" ")
    } else {
        extra.to_string()
    };
    writeln!(w, "{}", header(frame, CONTACT_PROPERTIES, &extra))?;
    for c in &frame.contacts {
        writeln!(
            w,
            "{} {} {} {} {:?} {} {} {} {}",
            v(c.point),
            c.i,
            c.j,
            v(c.normal),
            c.overlap,
            v(c.normal_force),
            v(c.tangential_force),
            flag(c.sliding),
            flag(c.is_end)
        )?;
    }
    Ok(())
}

fn bad(message: impl Into<String>) -> ExportError {
    ExportError::Format(message.into())
}

/// The `key=value` pairs of a comment line (values may be quoted).
fn comment_pairs(line: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut rest = line.trim();
    while let Some(eq) = rest.find('=') {
        let key = rest[..eq].trim().to_string();
        let after = &rest[eq + 1..];
        let (value, tail) = match after.strip_prefix('"') {
            Some(quoted) => match quoted.find('"') {
                Some(end) => (&quoted[..end], &quoted[end + 1..]),
                None => (quoted, ""),
            },
            None => match after.find(char::is_whitespace) {
                Some(end) => (&after[..end], &after[end..]),
                None => (after, ""),
            },
        };
        out.insert(key, value.to_string());
        rest = tail.trim_start();
    }
    out
}

/// The first frame of an extended XYZ text: its comment pairs and its columns by name, each the list of
/// the words of that column on every line.
struct Table {
    pairs: BTreeMap<String, String>,
    columns: BTreeMap<String, Vec<Vec<String>>>,
}

fn table(text: &str) -> Result<Table> {
    let mut lines = text.lines();
    let n: usize = lines.next().and_then(|l| l.trim().parse().ok()).ok_or_else(|| bad("line 1: not a count of lines"))?;
    let pairs = comment_pairs(lines.next().ok_or_else(|| bad("line 2 (the comment line) is missing"))?);
    let properties = pairs.get("Properties").ok_or_else(|| bad("line 2: no Properties= key"))?;
    let spec: Vec<&str> = properties.split(':').collect();
    if spec.len() % 3 != 0 {
        return Err(bad(format!("line 2: Properties={properties} is not name:type:count triples")));
    }
    let layout: Vec<(String, usize)> = spec
        .chunks(3)
        .map(|t| t[2].parse().map(|count| (t[0].to_string(), count)).map_err(|_| bad(format!("line 2: count {} of {}", t[2], t[0]))))
        .collect::<Result<_>>()?;
    let mut columns: BTreeMap<String, Vec<Vec<String>>> = layout.iter().map(|(name, _)| (name.clone(), Vec::new())).collect();
    for k in 0..n {
        let line = lines.next().ok_or_else(|| bad(format!("{n} lines announced, {k} found")))?;
        let mut words = line.split_whitespace();
        for (name, count) in &layout {
            let got: Vec<String> = words.by_ref().take(*count).map(str::to_string).collect();
            if got.len() != *count {
                return Err(bad(format!("line {}: too few columns for {name}", k + 3)));
            }
            columns.get_mut(name).expect("every column has its list").push(got);
        }
    }
    Ok(Table { pairs, columns })
}

fn numbers(words: &str, what: &str) -> Result<Vec<Real>> {
    words.split_whitespace().map(|w| w.parse::<Real>().map_err(|_| bad(format!("{what}: {w} is not a number")))).collect()
}

impl Table {
    fn reals(&self, name: &str) -> Option<Result<Vec<Vec<Real>>>> {
        self.columns.get(name).map(|rows| {
            rows.iter()
                .map(|row| row.iter().map(|w| w.parse::<Real>().map_err(|_| bad(format!("{name}: {w} is not a number")))).collect())
                .collect()
        })
    }

    fn vectors(&self, name: &str) -> Result<Vec<Vec3>> {
        let rows = self.reals(name).ok_or_else(|| bad(format!("no {name} column")))??;
        rows.iter()
            .map(|r| if r.len() == 3 { Ok(Vec3::new(r[0], r[1], r[2])) } else { Err(bad(format!("{name} needs 3 components"))) })
            .collect()
    }

    fn scalars(&self, name: &str) -> Option<Result<Vec<Real>>> {
        self.reals(name).map(|r| r.map(|rows| rows.into_iter().map(|v| v[0]).collect()))
    }

    fn pair_number(&self, key: &str) -> Option<Result<Real>> {
        self.pairs.get(key).map(|s| s.parse().map_err(|_| bad(format!("{key}={s} is not a number"))))
    }

    /// The cell, checked to be a Lees-Edwards cell, and the shift from the file's coordinates to the
    /// centred cell's.
    fn cell(&self) -> Result<(Vec3, Real, Vec3)> {
        let lattice = self.pairs.get("Lattice").ok_or_else(|| bad("no Lattice= key: a periodic cell is needed"))?;
        let l = numbers(lattice, "Lattice")?;
        if l.len() != 9 {
            return Err(bad(format!("Lattice=\"{lattice}\" needs 9 numbers")));
        }
        if [l[1], l[2], l[5], l[6], l[7]].iter().any(|&x| x != 0.0) {
            return Err(bad(format!(
                "Lattice=\"{lattice}\" is not a Lees-Edwards cell: a along x, b in the x-y plane, c along z are needed"
            )));
        }
        let (edges, tilt) = (Vec3::new(l[0], l[4], l[8]), l[3]);
        let centre = Vec3::new(0.5 * (edges.x + tilt), 0.5 * edges.y, 0.5 * edges.z);
        let origin = match self.pairs.get("Origin") {
            Some(o) => {
                let o = numbers(o, "Origin")?;
                if o.len() != 3 {
                    return Err(bad("Origin needs 3 numbers"));
                }
                Vec3::new(o[0], o[1], o[2])
            }
            None => Vec3::ZERO,
        };
        Ok((edges, tilt, (origin + centre) * -1.0))
    }
}

/// The rods of the first frame of an extended XYZ text, from this module's files or others with a
/// Lees-Edwards `Lattice`, `pos` and a size (`radius`, or `aspherical_shape`) and an orientation (`axis`,
/// or the `orientation` quaternion in OVITO's order). Without `strain` the strain is `tilt / Ly`;
/// without `length`, the cylinder length is `aspherical_shape`'s `z`; without `mass`, 1.
pub fn read_rods(text: &str) -> Result<Frame> {
    let t = table(text)?;
    let (edges, tilt, shift) = t.cell()?;
    let positions: Vec<Vec3> = t.vectors("pos")?.into_iter().map(|p| p + shift).collect();
    let n = positions.len();
    let shapes = t.reals("aspherical_shape").transpose()?;
    let radii = match t.scalars("radius").transpose()? {
        Some(r) => r,
        None => shapes.as_ref().map(|s| s.iter().map(|r| r[0]).collect()).ok_or_else(|| bad("no radius or aspherical_shape column"))?,
    };
    let lengths = match t.scalars("length").transpose()? {
        Some(l) => l,
        None => shapes.as_ref().map(|s| s.iter().map(|r| r[2]).collect()).ok_or_else(|| bad("no length or aspherical_shape column"))?,
    };
    let axes = match t.columns.contains_key("axis") {
        true => t.vectors("axis")?,
        false => {
            let q = t.reals("orientation").ok_or_else(|| bad("no axis or orientation column"))??;
            q.iter().map(|q| crate::quaternion::axis([q[3], q[0], q[1], q[2]])).collect()
        }
    };
    let masses = t.scalars("mass").transpose()?.unwrap_or_else(|| vec![1.0; n]);
    let mut types: Vec<RodType> = Vec::new();
    let mut type_ids = Vec::with_capacity(n);
    for k in 0..n {
        let (diameter, length) = (2.0 * radii[k], lengths[k]);
        let id = types.iter().position(|t| t.diameter == diameter && t.length == length).unwrap_or_else(|| {
            types.push(RodType { name: format!("d{diameter}"), diameter, length });
            types.len() - 1
        });
        type_ids.push(id as u32);
    }
    Ok(Frame {
        edges,
        tilt,
        strain: t.pair_number("strain").transpose()?.unwrap_or(tilt / edges.y),
        time: t.pair_number("time").transpose()?.unwrap_or(0.0),
        step: t.pair_number("step").transpose()?.unwrap_or(0.0) as u64,
        positions,
        axes,
        types,
        type_ids,
        masses,
        contacts: Vec::new(),
    })
}

/// The contact network of a `.contacts.xyz` text, in the centred cell's coordinates.
pub fn read_contacts(text: &str) -> Result<Vec<ContactRecord>> {
    let t = table(text)?;
    let (_, _, shift) = t.cell()?;
    let index = |name: &str| -> Result<Vec<u32>> {
        let rows = t.columns.get(name).ok_or_else(|| bad(format!("no {name} column")))?;
        rows.iter().map(|r| r[0].parse().map_err(|_| bad(format!("{name}: {} is not a rod index", r[0])))).collect()
    };
    let truth = |name: &str| -> Result<Vec<bool>> {
        let rows = t.columns.get(name).ok_or_else(|| bad(format!("no {name} column")))?;
        Ok(rows.iter().map(|r| matches!(r[0].as_str(), "T" | "True" | "true" | "1")).collect())
    };
    let (points, i, j) = (t.vectors("pos")?, index("i")?, index("j")?);
    let (normals, overlaps) = (t.vectors("normal")?, t.scalars("overlap").ok_or_else(|| bad("no overlap column"))??);
    let (fn_, ft) = (t.vectors("normal_force")?, t.vectors("tangential_force")?);
    let (sliding, end) = (truth("sliding")?, truth("end")?);
    Ok((0..points.len())
        .map(|k| ContactRecord {
            i: i[k],
            j: j[k],
            point: points[k] + shift,
            normal: normals[k],
            overlap: overlaps[k],
            normal_force: fn_[k],
            tangential_force: ft[k],
            sliding: sliding[k],
            is_end: end[k],
            spring: Vec3::ZERO,
        })
        .collect())
}
