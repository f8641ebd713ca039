//! The eleven muscles of the model by name, and their sides.
//!
//! Paired muscles are one set with both sides; a side may be addressed as
//! `STY_L` / `STY_R`. Left is the subject's left, y > 0 in the head frame.

use std::fmt;

/// One of the eleven muscles of the chapter's model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Muscle {
    /// Genioglossus anterior.
    GGA,
    /// Genioglossus medium.
    GGM,
    /// Genioglossus posterior.
    GGP,
    /// Styloglossus.
    STY,
    /// Hyoglossus.
    HG,
    /// Verticalis.
    VERT,
    /// Transversalis.
    TRANS,
    /// Superior longitudinalis (the one unpaired muscle).
    SL,
    /// Inferior longitudinalis.
    IL,
    /// Geniohyoid.
    GH,
    /// Mylohyoid.
    MH,
}

impl Muscle {
    /// All eleven, in the chapter's order of presentation.
    pub const ALL: [Muscle; 11] = [
        Muscle::GGA,
        Muscle::GGM,
        Muscle::GGP,
        Muscle::STY,
        Muscle::HG,
        Muscle::VERT,
        Muscle::TRANS,
        Muscle::SL,
        Muscle::IL,
        Muscle::GH,
        Muscle::MH,
    ];

    /// The abbreviation used in files and on the command line.
    pub fn abbreviation(self) -> &'static str {
        match self {
            Muscle::GGA => "GGA",
            Muscle::GGM => "GGM",
            Muscle::GGP => "GGP",
            Muscle::STY => "STY",
            Muscle::HG => "HG",
            Muscle::VERT => "VERT",
            Muscle::TRANS => "TRANS",
            Muscle::SL => "SL",
            Muscle::IL => "IL",
            Muscle::GH => "GH",
            Muscle::MH => "MH",
        }
    }

    /// The full anatomical name.
    pub fn full_name(self) -> &'static str {
        match self {
            Muscle::GGA => "genioglossus anterior",
            Muscle::GGM => "genioglossus medium",
            Muscle::GGP => "genioglossus posterior",
            Muscle::STY => "styloglossus",
            Muscle::HG => "hyoglossus",
            Muscle::VERT => "verticalis",
            Muscle::TRANS => "transversalis",
            Muscle::SL => "superior longitudinalis",
            Muscle::IL => "inferior longitudinalis",
            Muscle::GH => "geniohyoid",
            Muscle::MH => "mylohyoid",
        }
    }

    /// Parses an abbreviation (case-insensitive).
    pub fn parse(s: &str) -> Option<Muscle> {
        Muscle::ALL
            .into_iter()
            .find(|m| m.abbreviation().eq_ignore_ascii_case(s))
    }
}

impl fmt::Display for Muscle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.abbreviation())
    }
}

/// A side of the body. Left is y > 0 in the head frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    Left,
    Right,
}

/// A muscle name as written in a file: a muscle, optionally one side of it
/// (`GGP`, `GGP_L`, `GGP_R`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MuscleName {
    pub muscle: Muscle,
    pub side: Option<Side>,
}

impl MuscleName {
    /// Parses `GGP`, `GGP_L` or `GGP_R` (case-insensitive). `None` when the
    /// name is not one of the eleven muscles.
    pub fn parse(s: &str) -> Option<MuscleName> {
        let upper = s.trim().to_ascii_uppercase();
        if let Some(base) = upper.strip_suffix("_L") {
            return Muscle::parse(base).map(|muscle| MuscleName {
                muscle,
                side: Some(Side::Left),
            });
        }
        if let Some(base) = upper.strip_suffix("_R") {
            return Muscle::parse(base).map(|muscle| MuscleName {
                muscle,
                side: Some(Side::Right),
            });
        }
        Muscle::parse(&upper).map(|muscle| MuscleName { muscle, side: None })
    }

    /// Whether an activation addressed to `self` drives a muscle set named
    /// `set` (for a side-less set, only the elements on the addressed side
    /// are driven; see [`MuscleName::drives_side`]).
    pub fn addresses(&self, set: &MuscleName) -> bool {
        self.muscle == set.muscle
            && match (self.side, set.side) {
                (None, _) => true,
                (Some(a), Some(b)) => a == b,
                (Some(_), None) => true,
            }
    }

    /// For a side-less set addressed by a sided name, whether an element whose
    /// centroid has lateral coordinate `y` (m) lies on the addressed side.
    pub fn drives_side(&self, set: &MuscleName, y: f64) -> bool {
        match (self.side, set.side) {
            (Some(Side::Left), None) => y > 0.0,
            (Some(Side::Right), None) => y < 0.0,
            _ => true,
        }
    }
}

impl fmt::Display for MuscleName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.side {
            None => write!(f, "{}", self.muscle),
            Some(Side::Left) => write!(f, "{}_L", self.muscle),
            Some(Side::Right) => write!(f, "{}_R", self.muscle),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_names_and_sides() {
        let n = MuscleName::parse("sty_l").unwrap();
        assert_eq!(n.muscle, Muscle::STY);
        assert_eq!(n.side, Some(Side::Left));
        assert_eq!(n.to_string(), "STY_L");
        assert!(MuscleName::parse("XYZ").is_none());
        assert!(MuscleName::parse("GGP").unwrap().side.is_none());
    }

    #[test]
    fn addressing() {
        let sty = MuscleName::parse("STY").unwrap();
        let sty_l = MuscleName::parse("STY_L").unwrap();
        let sty_r = MuscleName::parse("STY_R").unwrap();
        assert!(sty.addresses(&sty_l));
        assert!(sty_l.addresses(&sty_l));
        assert!(!sty_l.addresses(&sty_r));
        assert!(sty_l.addresses(&sty));
        assert!(sty_l.drives_side(&sty, 0.01));
        assert!(!sty_l.drives_side(&sty, -0.01));
    }
}
