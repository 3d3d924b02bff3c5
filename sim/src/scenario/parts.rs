//! The NIST Assembly Task Board 1's pegs and holes by name (`[part] nist = "round_8"`): the
//! figures and their sources are in docs/reference.md, "Parts". A name fills the `[peg]` and
//! `[hole]` fields it knows before the file's tables are read, so a field the file gives beside
//! it wins; the summary lists those.

use serde::{Deserialize, Serialize};

/// A part of the board.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
pub enum NistPart {
    #[serde(rename = "round_4")]
    Round4,
    #[serde(rename = "round_8")]
    Round8,
    #[serde(rename = "round_12")]
    Round12,
    #[serde(rename = "round_16")]
    Round16,
    #[serde(rename = "ket_8")]
    Ket8,
    #[serde(rename = "ket_12")]
    Ket12,
    #[serde(rename = "ket_16")]
    Ket16,
}

/// A part's peg section and its hole's fit, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fit {
    /// A round pin of `diameter` in a hole `clearance` wider.
    Round { diameter: f64, clearance: f64 },
    /// A rectangular ("KET") pin `width` × `height` in a hole `clearance` wider on each side.
    Rectangular {
        width: f64,
        height: f64,
        clearance: f64,
    },
}

impl NistPart {
    /// Every part, in the board's order.
    pub const ALL: [NistPart; 7] = [
        NistPart::Round4,
        NistPart::Round8,
        NistPart::Round12,
        NistPart::Round16,
        NistPart::Ket8,
        NistPart::Ket12,
        NistPart::Ket16,
    ];

    /// The name a scenario gives it.
    pub fn name(self) -> &'static str {
        match self {
            NistPart::Round4 => "round_4",
            NistPart::Round8 => "round_8",
            NistPart::Round12 => "round_12",
            NistPart::Round16 => "round_16",
            NistPart::Ket8 => "ket_8",
            NistPart::Ket12 => "ket_12",
            NistPart::Ket16 => "ket_16",
        }
    }

    /// The part of a name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The section and the fit. Round pins: IndustReal's peg diameters in the board's drilled
    /// holes (4.1, 8.1, 12.2, 16.5 mm). KET pins: the board's sections; their holes take the
    /// clearance of the round hole of the same longest side (cdsim's rule, the board's drawing
    /// gives no KET clearance).
    pub fn fit(self) -> Fit {
        let round = |d: f64, hole: f64| Fit::Round {
            diameter: d,
            clearance: hole - d,
        };
        let ket = |w: f64, h: f64, clearance: f64| Fit::Rectangular {
            width: w,
            height: h,
            clearance,
        };
        match self {
            NistPart::Round4 => round(0.003988, 0.0041),
            NistPart::Round8 => round(0.007986, 0.0081),
            NistPart::Round12 => round(0.011983, 0.0122),
            NistPart::Round16 => round(0.015983, 0.0165),
            NistPart::Ket8 => ket(0.008, 0.007, 0.0081 - 0.007986),
            NistPart::Ket12 => ket(0.012, 0.008, 0.0122 - 0.011983),
            NistPart::Ket16 => ket(0.016, 0.010, 0.0165 - 0.015983),
        }
    }

    /// The fields it fills, as `(table, key, value)`: the section, the clearance and the
    /// board's optional 45° chamfer of 0.1 × the largest side.
    pub fn fields(self) -> Vec<(&'static str, &'static str, toml::Value)> {
        let f = |v: f64| toml::Value::Float(v);
        match self.fit() {
            Fit::Round {
                diameter,
                clearance,
            } => vec![
                ("peg", "shape", toml::Value::String("round".into())),
                ("peg", "diameter", f(diameter)),
                ("hole", "clearance", f(clearance)),
                ("hole", "chamfer", f(0.1 * (diameter + clearance))),
            ],
            Fit::Rectangular {
                width,
                height,
                clearance,
            } => vec![
                ("peg", "shape", toml::Value::String("rectangular".into())),
                ("peg", "width", f(width)),
                ("peg", "height", f(height)),
                ("hole", "clearance", f(clearance)),
                ("hole", "chamfer", f(0.1 * (width.max(height) + clearance))),
            ],
        }
    }
}

/// `table` with `[part] nist`'s fields filled in where `[peg]`/`[hole]` leave them out, and the
/// dotted names of those it set itself (the overrides). A table without `part.nist` comes back
/// as it is; an unknown name is an error naming the board's parts.
pub fn resolve(table: &toml::Table) -> Result<(toml::Table, Vec<String>), String> {
    let Some(toml::Value::String(name)) = table
        .get("part")
        .and_then(|p| p.as_table())
        .and_then(|p| p.get("nist"))
    else {
        // No name (or not a string: the typed read names that).
        return Ok((table.clone(), Vec::new()));
    };
    let part = NistPart::from_name(name).ok_or_else(|| {
        format!(
            "part.nist: unknown part `{name}`; the board's parts are {}",
            NistPart::ALL.map(|p| p.name()).join(", ")
        )
    })?;
    let mut out = table.clone();
    let mut overridden = Vec::new();
    for (section, key, value) in part.fields() {
        let entry = out
            .entry(section)
            .or_insert_with(|| toml::Value::Table(Default::default()));
        let Some(t) = entry.as_table_mut() else {
            return Err(format!("{section}: expected a table"));
        };
        if t.contains_key(key) {
            overridden.push(format!("{section}.{key}"));
        } else {
            t.insert(key.to_owned(), value);
        }
    }
    Ok((out, overridden))
}

/// The inverse of [`resolve`] on a table written from a resolved scenario: the fields the part
/// filled (equal to its values and not among `overridden`) are taken out again, so that a later
/// edit of `part.nist` fills them anew.
pub fn unresolve(table: &mut toml::Table, part: Option<NistPart>, overridden: &[String]) {
    let Some(part) = part else { return };
    for (section, key, value) in part.fields() {
        if overridden.iter().any(|o| *o == format!("{section}.{key}")) {
            continue;
        }
        if let Some(t) = table.get_mut(section).and_then(|v| v.as_table_mut())
            && t.get(key) == Some(&value)
        {
            t.remove(key);
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::parts::*;

    #[test]
    fn the_round_pins_have_industreals_diameters_in_the_boards_holes() {
        let Fit::Round {
            diameter,
            clearance,
        } = NistPart::Round8.fit()
        else {
            panic!("round_8 is round")
        };
        assert_eq!(diameter, 0.007986);
        assert!((clearance - 0.000114).abs() < 1e-12, "{clearance}");
        let Fit::Round { clearance, .. } = NistPart::Round4.fit() else {
            panic!("round_4 is round")
        };
        assert!((clearance - 0.000112).abs() < 1e-12, "{clearance}");
    }

    #[test]
    fn a_field_beside_the_name_wins_and_is_named() {
        let t: toml::Table =
            toml::from_str("[part]\nnist = \"ket_12\"\n[hole]\nclearance = 0.0003\n").unwrap();
        let (out, overridden) = resolve(&t).unwrap();
        assert_eq!(overridden, ["hole.clearance"]);
        assert_eq!(out["hole"]["clearance"].as_float(), Some(0.0003));
        assert_eq!(out["peg"]["width"].as_float(), Some(0.012));
        assert_eq!(out["peg"]["shape"].as_str(), Some("rectangular"));
        let mut back = out.clone();
        unresolve(&mut back, Some(NistPart::Ket12), &overridden);
        assert_eq!(back["hole"]["clearance"].as_float(), Some(0.0003));
        assert!(!back["peg"].as_table().unwrap().contains_key("width"));
    }

    #[test]
    fn an_unknown_part_is_refused_with_the_boards_names() {
        let t: toml::Table = toml::from_str("[part]\nnist = \"round_9\"\n").unwrap();
        let e = resolve(&t).unwrap_err();
        assert!(e.contains("round_9") && e.contains("ket_16"), "{e}");
    }
}
