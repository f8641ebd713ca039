//! glossa's default tongue: a deterministic, mapped hexahedral mesh of the
//! human tongue with its eleven muscles, its two fixed insertions and the
//! rigid walls of the oral cavity around it.
//!
//! # Where the numbers come from
//!
//! Section 1 of the chapter (Hermant, Perrier & Payan) gives the size of the
//! organ: a length of about 10 cm, a maximal width of 5 cm and a volume of
//! 60 to 80 cm^3, rooted on the hyoid bone (posterior, low), attached in
//! front to the mental spine of the mandible just behind the chin, resting
//! on the mouth floor (geniohyoid, mylohyoid) between the two, with a thin
//! and mobile tip. Section 3.1 gives the size of its mesh: 6,534 hexahedra on
//! 8,679 nodes, symmetric about the mid-sagittal plane. The profile below is
//! that of a mid-sagittal MRI of a tongue at rest, drawn by hand from those
//! numbers (it is not a subject's segmentation):
//!
//! | what                                   | value                                  |
//! |----------------------------------------|----------------------------------------|
//! | length (x), root face to tip           | 9.8 cm (x from -4.84 to +4.95 cm)      |
//! | maximal width (y)                      | 5.0 cm (palatal region, x = -0.4 cm)   |
//! | height, hyoid seat to top of dorsum    | 3.2 cm (top of dorsum at x = -2.2 cm)  |
//! | tip thickness                          | 0.8 cm                                 |
//! | volume                                 | 71.6 cm^3 (full), 71.0 cm^3 (coarse)   |
//!
//! # Geometry
//!
//! The body is one structured block of hexahedra on curvilinear parameters
//! `s` (root to tip, 0..1), `t` (right to left, -1..1, `t = 0` is the
//! mid-sagittal plane) and `r` (inferior base to dorsal surface, 0..1):
//!
//! - Two profile curves in the mid-sagittal plane, Catmull-Rom splines through
//!   the control points [`DORSUM_CM`] and [`BASE_CM`], each parametrised by
//!   its arc length: the dorsum rises from the vallecula (just above the
//!   hyoid, x = -4.5 cm, z = 0.45 cm) up the near-vertical pharyngeal face
//!   of the root, rounds over the velar and palatal regions (top at
//!   z = 3.2 cm) and descends over the blade to the top of the tip
//!   (x = 4.95 cm, z = 1.5 cm). The base runs from the root's seat on the
//!   hyoid (x = -3.5 cm, z = 0) forward and slightly up along the mouth
//!   floor, past the mental spine (x = 2.0 cm, z = 0.5 cm), under the free
//!   tip to the bottom of the tip (x = 4.75 cm, z = 0.7 cm).
//! - A point at (s, r) on the mid-sagittal plane lies on the straight segment
//!   from the base point B(s) to the dorsum point D(s), at fraction r (a
//!   ruled, fan-like map: the segments lean back in the root, stand up in the
//!   body and lean forward in the tip). The posterior face s = 0 is the short
//!   face from the hyoid seat up to the vallecula; the anterior face s = 1 is
//!   the front of the tip.
//! - Across: y = t * W(s)/2 * f(r), with the width profile W(s) of
//!   [`WIDTH_CM`] (2.8 cm at the root, 5.0 cm in the body, 2.4 cm at the
//!   front of the tip) and f(r) = 1 - c ((r - 0.45)/0.55)^2, c = 0.2 for
//!   sections 3 cm high or more and less for thinner ones, which rounds the
//!   sides (full width at 45 % of the height, 87 % at the base, 80 % at the
//!   dorsum). The dorsal surface is crowned: its lateral edges lie
//!   `drop(s) t^2` below the midline along the profile's normal (0.4 cm at
//!   the root, 0.15 cm at the tip, at most a quarter of the local height);
//!   the base's lateral edges curve up by `rise(s) t^2` (0.35 cm at the root,
//!   0.1 cm at the tip, at most a fifth of the height); the tip is rounded in
//!   plan view by moving the sides back by `0.22 q^2 t^2` cm,
//!   q = (s - 0.7)/0.3 in front of s = 0.7. These roundings are kept mild so
//!   that the corner elements keep a scaled Jacobian above 0.28 (a single
//!   mapped block cannot round its edges fully without flattening them).
//! - Resolution: [`Resolution::Full`] is 34 x 22 x 9 elements (6,732
//!   hexahedra, 8,050 nodes, close to the chapter's 6,534 / 8,679; a single
//!   structured block cannot have both numbers), [`Resolution::Coarse`] is
//!   13 x 10 x 6 (780 hexahedra, 1,078 nodes) of the same shape. `t` takes
//!   the values (2j - nj)/nj, exact negatives of each other, so that the node
//!   set is exactly symmetric: y -> -y maps it onto itself, bit for bit.
//!
//! Every coordinate is computed with +, -, *, / and sqrt only (no libm
//! transcendental function), so the output is bit-identical on every
//! platform.
//!
//! # Node sets (fixed in the chapter's simulations, section 3.3)
//!
//! - `hyoid`: the posterior inferior base, where the root sits on the hyoid
//!   bone: the base nodes at most 1 cm in front of the hyoid seat, and the
//!   lower half of the posterior face, across the whole width (the body and
//!   the greater horns of the U-shaped bone).
//! - `mandible`: the insertion on the mental spine: base nodes within 0.7 cm
//!   of x = 2.0 cm and within 1.5 cm of the midline.
//! - `sublingual`: the underside of the tongue in front of the spine, bound
//!   to the floor of the mouth (the sublingual folds over the sublingual
//!   glands, the mylohyoid and the symphysis) back from where the free
//!   tongue begins, [`FREE_TONGUE_CM`] behind the tip: the base nodes from
//!   the spine (x > 2.0 cm, outside `mandible`) to x = 3.35 cm, across the
//!   whole width. Section 3.3 of the chapter holds "the tongue on its
//!   inferior base ... in its front on its insertion on the mandible"; a
//!   free underside from the spine to the tip (2.95 cm) would be a lever
//!   hinged at the spine, which the body moving forward turns down (see
//!   Known limits). ArtiSynth's tongue likewise meets the floor 1.5 to 2 cm
//!   behind its tip.
//! - `mylohyoid_line`: the lateral origin of the mylohyoid on the inner
//!   surface of the mandible's body: the two lateral edges of the base
//!   (t = +-1) from the end of the hyoid seat forward to the mental spine
//!   (x <= 2.7 cm). Section 1: "the mandible and the mouth floor sustain the
//!   tongue"; the floor (GH, MH) is the mesh's lowest layer, and a sling
//!   only sustains when its edges are held: without them the base between
//!   the hyoid and the spine sags and the tongue rolls over the spine.
//!   ArtiSynth's tongue (`jawAttachments.txt`) holds lateral floor nodes to
//!   the jaw in the same way.
//! - `STY_L_insertion`, `STY_R_insertion`: the nodes of the STY elements of
//!   each side in its entry region (s < 0.36), where the fibres from the
//!   styloid reach the sides of the root; see Anchors.
//!
//! [`FIXED_SETS`] lists the sets the default boundary conditions hold
//! fixed: `hyoid`, `mandible`, `mylohyoid_line` and `sublingual`.
//!
//! # Anchors
//!
//! The styloglossus comes from outside the tongue: element fibre stress
//! pulls tissue toward tissue and cannot pull the tongue toward the styloid.
//! [`TongueModel::anchors`] ([`default_anchors`]) gives each styloid process
//! as an external origin ([`crate::terms::anchors`]): a Hill-type
//! point-to-point actuator from the styloid of each side to that side's
//! insertion set, driven by STY_L / STY_R, with F_max =
//! [`STY_MAX_FORCE_PER_SIDE_N`] (12 N: ArtiSynth's 24 N for STY taken as
//! the pair). The STY element fibres stay for the intrinsic continuation of
//! the muscle forward along the sides to the lower tip.
//!
//! # Muscles
//!
//! Each muscle is an element set with one unit fibre direction per element.
//! Sets overlap where the chapter says the fibres interleave. The element's
//! position is judged at its centroid, in the grid parameters (s, t, r) and
//! in space (x, y, z):
//!
//! - GGA, GGM, GGP (genioglossus): the fan near the midline (|y| < 0.9 cm),
//!   below SL (r < 0.83), with fibres along the unit vector from the mental
//!   spine origin M (3 mm below the base at x = 2.0 cm) to the centroid. The
//!   fan angle phi, measured in the sagittal plane from the backward
//!   horizontal, splits it: GGP -10..30 deg (the lowest fibres, along the
//!   floor and up the pharyngeal root), GGM 30..55 deg (to the velar region
//!   under SL), GGA 55..105 deg (the most anterior fibres, near-vertical,
//!   to the blade behind the tip). Contraction pulls the upper surface toward
//!   the fixed mental spine: GGA lowers the blade, GGM the middle of the
//!   dorsum; GGP pulls the root forward toward the spine.
//! - SL (superior longitudinalis, unpaired): the layer under the dorsal
//!   surface over its whole length and width (r > 0.83), fibres along the
//!   element's own root-to-tip grid axis, i.e. along the surface. It lies
//!   above the neutral surface of the tongue, so shortening curls the tip up.
//! - IL (inferior longitudinalis): low (0.08 < r < 0.42), lateral to GG
//!   (0.9 cm <= |y| < 1.9 cm) from the root (s > 0.1) to the tip, and across
//!   the lower half of the free tip in front of the mental spine; fibres along
//!   the root-to-tip axis. Below the neutral surface: it lowers and retracts
//!   the tip.
//! - TRANS and VERT: the upper body below SL (0.42 < r < 0.83) from the velar
//!   region to the tip (0.22 < s < 0.97), the same elements for both (about
//!   2 cm thick in the body, as in the chapter). TRANS fibres along y, VERT
//!   fibres along the mid-sagittal normal of the dorsum at the element's s.
//! - STY (styloglossus): the lateral band (|t| > 0.64) that runs from the
//!   upper sides of the root (high r at small s) forward and down the sides
//!   to the lower tip (r between 0.53 - 0.35 s and 0.97 - 0.35 s,
//!   0.12 < s < 0.96); fibres along the unit vector from the styloid process
//!   of the element's side, outside the tongue at (-6.8, +-3.5, 5.0) cm
//!   (2 cm behind the root, lateral and high), to the centroid.
//! - HG (hyoglossus): the sides of the root (|t| > 0.5, 0.03 < s < 0.32,
//!   0.05 < r < 0.6); fibres from the greater horn of the hyoid of that side,
//!   at (-3.9, +-1.7, -0.4) cm, to the centroid: up and slightly forward.
//!   It pulls the sides of the body down and back toward the fixed hyoid.
//! - GH (geniohyoid): the lowest layer (r < 0.1) near the midline
//!   (|y| < 0.9 cm) between the hyoid and the mental spine, fibres along the
//!   base (x).
//! - MH (mylohyoid): the lowest layer (r < 0.1) across the whole floor from
//!   the hyoid to just in front of the mental spine, fibres mostly
//!   transverse, (0.25, +-1, 0) normalised: from the midline raphe out and
//!   slightly forward to the mylohyoid lines of the mandible.
//!
//! # Obstacles
//!
//! Rigid triangle surfaces, normals toward the tongue, thickness 1.5 cm,
//! placed from the tongue's own surface so that the tongue at rest touches
//! none (the tests check the signed distance of every node):
//!
//! - `palate`: hard and soft palate, the dorsal surface from the velar region
//!   (s = 0.3) to the tip, widened to 1.4 times the tongue and offset along
//!   its normal by 9 mm at the midline (the vault) to 5.5 mm at the sides.
//! - `mandible`: the lower teeth and the lingual side of the alveolar
//!   process, a vertical U-shaped wall around the front and sides of the
//!   tongue from z = -0.3 cm to the occlusal plane z = 2.3 cm, 5 mm outside
//!   the tongue's plan-view outline (support-function offset), with a 1 cm
//!   ledge of the mandible's body below at z = -0.3 cm and the occlusal
//!   surface on top; and the anterior floor, under the free tip from the
//!   mental spine forward to the wall, 3.5 mm below the base (the
//!   symphysis and the anterior alveolar process under the sublingual
//!   floor, which carry the tip).
//! - `pharynx`: the posterior pharyngeal wall, 7 mm (along x) behind the
//!   root's most posterior point, curved forward at the sides (0.12 y^2), from
//!   z = -1 to 6.5 cm: a supine tongue (gravity along -x) falls back onto it.
//! - `upper_teeth`: the upper teeth and maxillary alveolar arch above the
//!   lower teeth (z = 2.4 to 3.7 cm), 6 mm outside the outline.
//!
//! Smallest gaps at rest (both resolutions): palate 5.6 mm, mandible 3.5 mm,
//! pharynx 7.2 mm, upper teeth 6.4 mm.
//!
//! # What it reproduces
//!
//! With [`FIXED_SETS`] fixed, the obstacles in contact and the styloid
//! anchors, each muscle at a = 0.1 moves the tongue in the chapter's
//! direction (section 3.4; `tests/tongue_motion.rs` checks them). What it
//! does not reproduce, and the probes behind that, are in
//! `docs/validation.md` (Known limits, and The tongue generator's probes).

use crate::mesh::AnchorSpec;
use crate::mesh::{Mesh, MeshError, MuscleSet, Obstacle};
use crate::muscle_names::{Muscle, MuscleName, Side};
use std::collections::BTreeMap;
use std::path::Path;

/// Centimetres to metres.
const CM: f64 = 0.01;

/// Names of the obstacles of [`TongueModel::obstacles`], in that order; each
/// is written as `NAME.obj` by [`write_default_set`].
pub const OBSTACLE_NAMES: [&str; 4] = ["palate", "mandible", "pharynx", "upper_teeth"];

/// Thickness of every obstacle (how far behind its surface a node still
/// counts as penetrating), m.
pub const OBSTACLE_THICKNESS: f64 = 0.015;

/// Mid-sagittal dorsal profile (x, z) in cm, from the vallecula up the
/// pharyngeal face, over the dorsum, to the top of the tip.
pub const DORSUM_CM: [[f64; 2]; 10] = [
    [-4.5, 0.45],
    [-4.85, 1.42],
    [-4.7, 2.1],
    [-4.0, 2.78],
    [-2.6, 3.16],
    [-0.8, 3.1],
    [1.0, 2.7],
    [2.7, 2.08],
    [4.0, 1.6],
    [4.95, 1.5],
];

/// Mid-sagittal inferior profile (x, z) in cm, from the hyoid seat along the
/// mouth floor and under the tip to the bottom of the tip.
pub const BASE_CM: [[f64; 2]; 7] = [
    [-3.5, 0.0],
    [-2.0, 0.1],
    [0.0, 0.3],
    [2.0, 0.5],
    [3.4, 0.62],
    [4.3, 0.68],
    [4.75, 0.7],
];

/// Full width W(s) in cm at root-to-tip parameter s: knots (s, W).
pub const WIDTH_CM: [[f64; 2]; 6] = [
    [0.0, 2.8],
    [0.2, 3.6],
    [0.45, 5.0],
    [0.65, 4.1],
    [0.85, 3.1],
    [1.0, 2.4],
];

/// x of the mental spine (the genioglossus origin) on the base, cm.
pub const MENTAL_SPINE_X_CM: f64 = 2.0;

/// Length of the free tongue, from the front of the tip back to where the
/// lingual frenulum binds the underside to the floor of the mouth, cm:
/// 1.6 cm, the lower end of the clinically normal range (Kotlow 1999,
/// "Ankyloglossia (tongue-tie): a diagnostic and treatment quandary",
/// Quintessence Int. 30: free tongue over 16 mm is normal).
pub const FREE_TONGUE_CM: f64 = 1.6;

/// Half-width of the genioglossus about the midline, cm.
const GG_HALF_WIDTH_CM: f64 = 0.9;

/// The styloid process of the left side (y > 0), cm; the right one mirrors it.
pub const STYLOID_LEFT_CM: [f64; 3] = [-6.8, 3.5, 5.0];

/// The greater horn of the hyoid of the left side, cm.
pub const HYOID_HORN_LEFT_CM: [f64; 3] = [-3.9, 1.7, -0.4];

/// Maximal force of the styloglossus's extrinsic part, per side, N: half of
/// the 24 N that ArtiSynth's tongue (Buchaillard et al. 2009,
/// `MuscleMaxForce.txt`) gives the styloglossus, taken as the pair's total.
pub const STY_MAX_FORCE_PER_SIDE_N: f64 = 12.0;

/// Root-to-tip parameter s below which an STY element is in the entry
/// region, where the fibres from the styloid reach the sides of the tongue
/// (its nodes are the insertion of the styloid anchor).
const STY_ENTRY_S: f64 = 0.36;

/// Mesh resolution of the default tongue.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Resolution {
    /// 13 x 10 x 6 = 780 hexahedra, for fast tests.
    Coarse,
    /// 34 x 22 x 9 = 6,732 hexahedra, 8,050 nodes: the default model (nine
    /// layers through the thickness, so that the thinnest, at the tip, are
    /// not so thin that they set a tiny time step).
    Full,
}

impl Resolution {
    pub const ALL: [Resolution; 2] = [Resolution::Coarse, Resolution::Full];

    /// Elements along s (root to tip), t (right to left) and r (base to dorsum).
    pub fn grid(self) -> [usize; 3] {
        match self {
            Resolution::Coarse => [13, 10, 6],
            Resolution::Full => [34, 22, 9],
        }
    }

    /// `coarse` or `full`.
    pub fn name(self) -> &'static str {
        match self {
            Resolution::Coarse => "coarse",
            Resolution::Full => "full",
        }
    }

    /// Parses `coarse` or `full` (case-insensitive).
    pub fn parse(s: &str) -> Option<Resolution> {
        Resolution::ALL
            .into_iter()
            .find(|r| r.name().eq_ignore_ascii_case(s.trim()))
    }

    /// The file name of the shipped mesh: `tongue_coarse.vtu`, `tongue_full.vtu`.
    pub fn file_name(self) -> String {
        format!("tongue_{}.vtu", self.name())
    }
}

impl std::fmt::Display for Resolution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Resolution {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Resolution::parse(s).ok_or_else(|| format!("unknown resolution '{s}' (coarse or full)"))
    }
}

/// The tongue mesh with the rigid walls around it, in the head frame, m.
#[derive(Clone, Debug, PartialEq)]
pub struct TongueModel {
    pub mesh: Mesh,
    /// In the order of [`OBSTACLE_NAMES`].
    pub obstacles: Vec<Obstacle>,
    /// External muscle origins (the styloid processes), for
    /// [`crate::model::Model::set_anchors`]; their node sets are in the mesh.
    pub anchors: Vec<AnchorSpec>,
}

/// The node sets of the default tongue that its boundary conditions hold
/// fixed (all components): the hyoid seat, the mental spine, the mylohyoid
/// lines and the sublingual underside.
pub const FIXED_SETS: [&str; 4] = ["hyoid", "mandible", "mylohyoid_line", "sublingual"];

/// The anchors of the default tongue: each styloid process pulling the
/// insertion of its styloglossus (`STY_L_insertion`, `STY_R_insertion`).
pub fn default_anchors() -> Vec<AnchorSpec> {
    [
        (Side::Left, 1.0, "STY_L_insertion"),
        (Side::Right, -1.0, "STY_R_insertion"),
    ]
    .into_iter()
    .map(|(side, sign, set)| AnchorSpec {
        muscle: MuscleName {
            muscle: Muscle::STY,
            side: Some(side),
        },
        position_m: [
            STYLOID_LEFT_CM[0] * CM,
            sign * STYLOID_LEFT_CM[1] * CM,
            STYLOID_LEFT_CM[2] * CM,
        ],
        node_set: set.into(),
        max_force_n: STY_MAX_FORCE_PER_SIDE_N,
    })
    .collect()
}

/// Node indices of reference points of a tongue mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Landmarks {
    /// The most anterior mid-sagittal node (front of the tip).
    pub tip: usize,
    /// The mid-sagittal upper-surface node nearest a quarter of the length
    /// behind the tip (front of the palatal region).
    pub blade: usize,
    /// The highest mid-sagittal node (top of the dorsum, velo-palatal region).
    pub dorsum: usize,
    /// The most posterior mid-sagittal node (pharyngeal face of the root).
    pub root: usize,
    /// The node of largest y (widest point, subject's left).
    pub left_side: usize,
    /// The node of smallest y (its mirror image when there is one).
    pub right_side: usize,
}

// ---------------------------------------------------------------- curves

/// A uniform Catmull-Rom spline through 2D points, parametrised by arc length
/// through a dense table (deterministic: plain arithmetic and sqrt).
struct Curve {
    p: Vec<[f64; 2]>,
    /// (spline parameter, cumulative length) samples.
    table: Vec<(f64, f64)>,
}

const CURVE_SAMPLES_PER_SEGMENT: usize = 256;

impl Curve {
    fn new(points: &[[f64; 2]]) -> Curve {
        let mut c = Curve {
            p: points.to_vec(),
            table: Vec::new(),
        };
        let nseg = points.len() - 1;
        let n = nseg * CURVE_SAMPLES_PER_SEGMENT;
        let mut len = 0.0;
        let mut prev = c.eval(0.0).0;
        c.table.push((0.0, 0.0));
        for k in 1..=n {
            let u = nseg as f64 * k as f64 / n as f64;
            let q = c.eval(u).0;
            len +=
                ((q[0] - prev[0]) * (q[0] - prev[0]) + (q[1] - prev[1]) * (q[1] - prev[1])).sqrt();
            c.table.push((u, len));
            prev = q;
        }
        c
    }

    fn length(&self) -> f64 {
        self.table.last().unwrap().1
    }

    /// Point and derivative at spline parameter u in [0, nseg].
    fn eval(&self, u: f64) -> ([f64; 2], [f64; 2]) {
        let n = self.p.len();
        let nseg = n - 1;
        let seg = (u.floor() as usize).min(nseg - 1);
        let w = u - seg as f64;
        let get = |i: isize| -> [f64; 2] {
            if i < 0 {
                // Reflect for a natural end tangent.
                let a = self.p[0];
                let b = self.p[1];
                [2.0 * a[0] - b[0], 2.0 * a[1] - b[1]]
            } else if i as usize >= n {
                let a = self.p[n - 1];
                let b = self.p[n - 2];
                [2.0 * a[0] - b[0], 2.0 * a[1] - b[1]]
            } else {
                self.p[i as usize]
            }
        };
        let i = seg as isize;
        let (p0, p1, p2, p3) = (get(i - 1), get(i), get(i + 1), get(i + 2));
        let w2 = w * w;
        let w3 = w2 * w;
        let mut pt = [0.0; 2];
        let mut d = [0.0; 2];
        for c in 0..2 {
            pt[c] = 0.5
                * (2.0 * p1[c]
                    + (p2[c] - p0[c]) * w
                    + (2.0 * p0[c] - 5.0 * p1[c] + 4.0 * p2[c] - p3[c]) * w2
                    + (3.0 * p1[c] - p0[c] - 3.0 * p2[c] + p3[c]) * w3);
            d[c] = 0.5
                * ((p2[c] - p0[c])
                    + 2.0 * (2.0 * p0[c] - 5.0 * p1[c] + 4.0 * p2[c] - p3[c]) * w
                    + 3.0 * (3.0 * p1[c] - p0[c] - 3.0 * p2[c] + p3[c]) * w2);
        }
        (pt, d)
    }

    /// Point and unit tangent at arc-length fraction f in [0, 1].
    fn at(&self, f: f64) -> ([f64; 2], [f64; 2]) {
        let target = f.clamp(0.0, 1.0) * self.length();
        // Binary search for the table interval holding `target`.
        let (mut lo, mut hi) = (0usize, self.table.len() - 1);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.table[mid].1 <= target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (u0, l0) = self.table[lo];
        let (u1, l1) = self.table[hi];
        let u = if l1 > l0 {
            u0 + (u1 - u0) * (target - l0) / (l1 - l0)
        } else {
            u0
        };
        let (p, d) = self.eval(u);
        let n = (d[0] * d[0] + d[1] * d[1]).sqrt();
        (p, [d[0] / n, d[1] / n])
    }
}

/// Cubic Hermite interpolation through knots (x, y) with Catmull-Rom slopes.
fn hermite(knots: &[[f64; 2]], x: f64) -> f64 {
    let n = knots.len();
    let x = x.clamp(knots[0][0], knots[n - 1][0]);
    let mut i = 0;
    while i + 2 < n && x > knots[i + 1][0] {
        i += 1;
    }
    let slope = |k: usize| -> f64 {
        if k == 0 {
            (knots[1][1] - knots[0][1]) / (knots[1][0] - knots[0][0])
        } else if k == n - 1 {
            (knots[n - 1][1] - knots[n - 2][1]) / (knots[n - 1][0] - knots[n - 2][0])
        } else {
            (knots[k + 1][1] - knots[k - 1][1]) / (knots[k + 1][0] - knots[k - 1][0])
        }
    };
    let (x0, y0) = (knots[i][0], knots[i][1]);
    let (x1, y1) = (knots[i + 1][0], knots[i + 1][1]);
    let h = x1 - x0;
    let w = (x - x0) / h;
    let w2 = w * w;
    let w3 = w2 * w;
    (2.0 * w3 - 3.0 * w2 + 1.0) * y0
        + (w3 - 2.0 * w2 + w) * h * slope(i)
        + (-2.0 * w3 + 3.0 * w2) * y1
        + (w3 - w2) * h * slope(i + 1)
}

// ---------------------------------------------------------------- the map

/// The parametric tongue: (s, t, r) -> (x, y, z) in cm.
struct Shape {
    dorsum: Curve,
    base: Curve,
}

/// Crown drop of the dorsum's lateral edges at t = +-1, cm.
fn crown_drop(s: f64) -> f64 {
    0.15 + 0.25 * (1.0 - s * s)
}

/// Upward curve of the base's lateral edges at t = +-1, cm.
fn base_rise(s: f64) -> f64 {
    let s2 = s * s;
    0.35 - 0.25 * s2 * s2
}

/// Backward shift of the sides at t = +-1 that rounds the tip in plan view, cm.
fn tip_round(s: f64) -> f64 {
    if s <= 0.7 {
        0.0
    } else {
        let q = (s - 0.7) / 0.3;
        0.22 * q * q
    }
}

/// Lateral rounding of the sides: the fraction of the half-width at height
/// r, for a section of height `height` cm (thin sections are rounded less,
/// so that the sides of the tip stay near vertical).
fn side_profile(r: f64, height: f64) -> f64 {
    let q = (r - 0.45) / 0.55;
    let c = 0.2 * (height / 3.0).min(1.0);
    1.0 - c * q * q
}

impl Shape {
    fn new() -> Shape {
        Shape {
            dorsum: Curve::new(&DORSUM_CM),
            base: Curve::new(&BASE_CM),
        }
    }

    fn half_width(&self, s: f64) -> f64 {
        0.5 * hermite(&WIDTH_CM, s)
    }

    /// Mid-sagittal outward unit normal (x, z) of the dorsum at s.
    fn dorsal_normal(&self, s: f64) -> [f64; 2] {
        let (_, td) = self.dorsum.at(s);
        [-td[1], td[0]]
    }

    /// The point at (s, t, r), cm.
    fn point(&self, s: f64, t: f64, r: f64) -> [f64; 3] {
        let (b, _) = self.base.at(s);
        let (d, td) = self.dorsum.at(s);
        let nd = [-td[1], td[0]];
        let t2 = t * t;
        let height = ((d[0] - b[0]) * (d[0] - b[0]) + (d[1] - b[1]) * (d[1] - b[1])).sqrt();
        let drop = crown_drop(s).min(0.25 * height) * t2;
        let dx = d[0] - drop * nd[0];
        let dz = d[1] - drop * nd[1];
        let bx = b[0];
        let bz = b[1] + base_rise(s).min(0.2 * height) * t2;
        let x = bx + r * (dx - bx) - tip_round(s) * t2;
        let z = bz + r * (dz - bz);
        let y = t * self.half_width(s) * side_profile(r, height);
        [x, y, z]
    }

    /// Arc-length fraction of the base at which its x equals `x` (bisection).
    fn base_s_at_x(&self, x: f64) -> f64 {
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.base.at(mid).0[0] < x {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Points on the whole boundary of the tongue (resolution independent,
    /// and containing every node of both resolutions' boundaries), cm.
    fn boundary_samples(&self) -> Vec<[f64; 3]> {
        // Multiples of both grids: 156 = 6*26 = 12*13, 110 = 5*22 = 11*10, 12 = 12*1 = 6*2.
        let (ns, nt, nr) = (156usize, 110usize, 12usize);
        let mut q = Vec::new();
        let sv = |i: usize| i as f64 / ns as f64;
        let tv = |j: usize| (2 * j as isize - nt as isize) as f64 / nt as f64;
        let rv = |k: usize| k as f64 / nr as f64;
        for i in 0..=ns {
            for k in 0..=nr {
                q.push(self.point(sv(i), 1.0, rv(k)));
                q.push(self.point(sv(i), -1.0, rv(k)));
            }
            for j in 0..=nt {
                q.push(self.point(sv(i), tv(j), 0.0));
                q.push(self.point(sv(i), tv(j), 1.0));
            }
        }
        for j in 0..=nt {
            for k in 0..=nr {
                q.push(self.point(0.0, tv(j), rv(k)));
                q.push(self.point(1.0, tv(j), rv(k)));
            }
        }
        q
    }
}

// ---------------------------------------------------------------- small vector helpers

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale3(a: [f64; 3], k: f64) -> [f64; 3] {
    [a[0] * k, a[1] * k, a[2] * k]
}
fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit3(a: [f64; 3]) -> [f64; 3] {
    let n = dot3(a, a).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

// ---------------------------------------------------------------- generation

/// Generates the default tongue at the given resolution. The mesh has passed
/// [`Mesh::validate`]; the generator is deterministic and its output is
/// checked by the tests, so a failure here is a bug (use [`try_generate`] to
/// get the error instead of a panic).
pub fn generate(resolution: Resolution) -> TongueModel {
    match try_generate(resolution) {
        Ok(m) => m,
        Err(e) => panic!("the built-in tongue generator produced an invalid mesh: {e}"),
    }
}

/// [`generate`], returning the validation error instead of panicking.
pub fn try_generate(resolution: Resolution) -> Result<TongueModel, MeshError> {
    let shape = Shape::new();
    let mut mesh = build_mesh(&shape, resolution);
    mesh.validate()?;
    let obstacles = build_obstacles(&shape);
    for o in &obstacles {
        o.validate(&mesh.source)?;
    }
    Ok(TongueModel {
        mesh,
        obstacles,
        anchors: default_anchors(),
    })
}

fn build_mesh(shape: &Shape, resolution: Resolution) -> Mesh {
    let [ni, nj, nk] = resolution.grid();
    let node = |i: usize, j: usize, k: usize| (i + (ni + 1) * (j + (nj + 1) * k)) as u32;
    let sv = |i: usize| i as f64 / ni as f64;
    let tv = |j: usize| (2 * j as isize - nj as isize) as f64 / nj as f64;
    let rv = |k: usize| k as f64 / nk as f64;

    let mut mesh = Mesh {
        source: format!("generated:tongue_{}", resolution.name()),
        ..Default::default()
    };
    for k in 0..=nk {
        for j in 0..=nj {
            for i in 0..=ni {
                let p = shape.point(sv(i), tv(j), rv(k));
                mesh.nodes.push([p[0] * CM, p[1] * CM, p[2] * CM]);
            }
        }
    }
    mesh.node_ids = (1..=mesh.nodes.len() as u64).collect();
    // Element (i, j, k) and its centroid parameters.
    let mut params = Vec::with_capacity(ni * nj * nk);
    for k in 0..nk {
        for j in 0..nj {
            for i in 0..ni {
                mesh.elements
                    .push(crate::element::hex8::grid_cell(i, j, k, node));
                params.push([
                    (i as f64 + 0.5) / ni as f64,
                    (2 * j as isize + 1 - nj as isize) as f64 / nj as f64,
                    (k as f64 + 0.5) / nk as f64,
                ]);
            }
        }
    }
    mesh.element_ids = (1..=mesh.elements.len() as u64).collect();

    // Node sets.
    let b0 = shape.base.at(0.0).0;
    let mut hyoid = Vec::new();
    let mut mandible = Vec::new();
    let mut mylohyoid = Vec::new();
    let mut sublingual = Vec::new();
    let x_free = DORSUM_CM[DORSUM_CM.len() - 1][0] - FREE_TONGUE_CM;
    for k in 0..=nk {
        for j in 0..=nj {
            for i in 0..=ni {
                let n = node(i, j, k);
                let p = mesh.nodes[n as usize];
                let (x, y) = (p[0] / CM, p[1] / CM);
                let on_base = k == 0;
                let seat = on_base && x <= b0[0] + 1.0;
                let posterior_face = i == 0 && 2 * k <= nk;
                if seat || posterior_face {
                    hyoid.push(n);
                }
                let spine = on_base && (x - MENTAL_SPINE_X_CM).abs() <= 0.7 && y.abs() <= 1.5;
                if spine {
                    mandible.push(n);
                }
                // The underside bound to the floor of the mouth, from the
                // spine forward to where the free tongue begins.
                if on_base && !spine && x > MENTAL_SPINE_X_CM && x <= x_free {
                    sublingual.push(n);
                }
                // The mylohyoid's lateral origin on the mandible: the base's
                // lateral edges from the hyoid seat to the mental spine.
                let lateral = j == 0 || j == nj;
                if on_base && lateral && !seat && x <= MENTAL_SPINE_X_CM + 0.7 {
                    mylohyoid.push(n);
                }
            }
        }
    }
    hyoid.sort_unstable();
    mandible.sort_unstable();
    mesh.node_sets = BTreeMap::from([
        ("hyoid".to_string(), hyoid),
        ("mandible".to_string(), mandible),
        ("mylohyoid_line".to_string(), mylohyoid),
        ("sublingual".to_string(), sublingual),
    ]);

    mesh.muscles = build_muscles(shape, &mesh, &params);
    // The styloglossus insertions: the nodes of its elements in the entry
    // region, by side.
    let sty = mesh
        .muscles
        .iter()
        .find(|m| m.name.muscle == Muscle::STY)
        .expect("the generator makes STY");
    let mut insertion = [Vec::new(), Vec::new()];
    for &e in &sty.elements {
        if params[e as usize][0] < STY_ENTRY_S {
            let side = usize::from(mesh.element_centroid(e as usize)[1] < 0.0);
            insertion[side].extend_from_slice(&mesh.elements[e as usize]);
        }
    }
    for (name, mut nodes) in ["STY_L_insertion", "STY_R_insertion"]
        .into_iter()
        .zip(insertion)
    {
        nodes.sort_unstable();
        nodes.dedup();
        mesh.node_sets.insert(name.to_string(), nodes);
    }
    mesh
}

/// The element's mean edge vectors along s, t and r (cm-free: unnormalised).
fn local_axes(x: &[[f64; 3]; 8]) -> [[f64; 3]; 3] {
    let mut a = [[0.0; 3]; 3];
    for c in 0..3 {
        a[0][c] = 0.25
            * ((x[1][c] - x[0][c])
                + (x[2][c] - x[3][c])
                + (x[5][c] - x[4][c])
                + (x[6][c] - x[7][c]));
        a[1][c] = 0.25
            * ((x[3][c] - x[0][c])
                + (x[2][c] - x[1][c])
                + (x[7][c] - x[4][c])
                + (x[6][c] - x[5][c]));
        a[2][c] = 0.25
            * ((x[4][c] - x[0][c])
                + (x[5][c] - x[1][c])
                + (x[6][c] - x[2][c])
                + (x[7][c] - x[3][c]));
    }
    a
}

/// Whether the sagittal direction u = (backward, up) makes an angle greater
/// than alpha (given by its cosine and sine) with the backward horizontal.
fn beyond(u: [f64; 2], cos_a: f64, sin_a: f64) -> bool {
    cos_a * u[1] - sin_a * u[0] > 0.0
}

// cos and sin of the fan boundaries, written out so that no libm call decides
// which element belongs to which part of the genioglossus.
const COS_M10: f64 = 0.984_807_753_012_208;
const SIN_M10: f64 = -0.173_648_177_666_930_3;
const COS_30: f64 = 0.866_025_403_784_438_6;
const SIN_30: f64 = 0.5;
const COS_55: f64 = 0.573_576_436_351_046;
const SIN_55: f64 = 0.819_152_044_288_992;
const COS_105: f64 = -0.258_819_045_102_520_8;
const SIN_105: f64 = 0.965_925_826_289_068_3;

fn build_muscles(shape: &Shape, mesh: &Mesh, params: &[[f64; 3]]) -> Vec<MuscleSet> {
    let mut sets: BTreeMap<Muscle, (Vec<u32>, Vec<[f64; 3]>)> = BTreeMap::new();
    let mut add = |m: Muscle, e: usize, a: [f64; 3]| {
        let entry = sets.entry(m).or_default();
        entry.0.push(e as u32);
        entry.1.push(unit3(a));
    };
    let s_spine = shape.base_s_at_x(MENTAL_SPINE_X_CM);
    let spine = shape.base.at(s_spine).0;
    // The genioglossus origin: 3 mm below the base, in the bone.
    let origin = [spine[0], 0.0, spine[1] - 0.3];
    let b0 = shape.base.at(0.0).0;
    for e in 0..mesh.elements.len() {
        let [s, t, r] = params[e];
        let cm = mesh.element_centroid(e);
        let c = [cm[0] / CM, cm[1] / CM, cm[2] / CM];
        let axes = local_axes(&mesh.element_nodes(e));
        let along = axes[0];
        let side = if c[1] > 0.0 { 1.0 } else { -1.0 };
        let ay = c[1].abs();

        // Genioglossus fan.
        if ay < GG_HALF_WIDTH_CM && r < 0.83 {
            let d = sub3(c, origin);
            let u = [-d[0], d[2]];
            if beyond(u, COS_M10, SIN_M10) && !beyond(u, COS_105, SIN_105) {
                let m = if !beyond(u, COS_30, SIN_30) {
                    Muscle::GGP
                } else if !beyond(u, COS_55, SIN_55) {
                    Muscle::GGM
                } else {
                    Muscle::GGA
                };
                add(m, e, d);
            }
        }
        // Superior longitudinalis: the layer under the dorsal surface.
        if r > 0.83 {
            add(Muscle::SL, e, along);
        }
        // Inferior longitudinalis: low, lateral to GG; the lower free tip.
        if r > 0.08 && r < 0.42 && s > 0.1 {
            let lateral = (GG_HALF_WIDTH_CM..1.9).contains(&ay);
            let free_tip = c[0] > spine[0] + 0.5 && ay < 1.9;
            if lateral || free_tip {
                add(Muscle::IL, e, along);
            }
        }
        // Transversalis and verticalis: the upper body under SL.
        if r > 0.42 && r < 0.83 && s > 0.22 && s < 0.97 {
            add(Muscle::TRANS, e, [0.0, 1.0, 0.0]);
            let n = shape.dorsal_normal(s);
            add(Muscle::VERT, e, [n[0], 0.0, n[1]]);
        }
        // Styloglossus: the lateral band from the upper root to the lower tip.
        let r_mid = 0.75 - 0.35 * s;
        if t.abs() > 0.64 && s > 0.12 && s < 0.96 && (r - r_mid).abs() < 0.22 {
            let sty = [
                STYLOID_LEFT_CM[0],
                side * STYLOID_LEFT_CM[1],
                STYLOID_LEFT_CM[2],
            ];
            add(Muscle::STY, e, sub3(c, sty));
        }
        // Hyoglossus: the sides of the root, from the greater horns.
        if t.abs() > 0.5 && s > 0.03 && s < 0.32 && r > 0.05 && r < 0.6 {
            let horn = [
                HYOID_HORN_LEFT_CM[0],
                side * HYOID_HORN_LEFT_CM[1],
                HYOID_HORN_LEFT_CM[2],
            ];
            add(Muscle::HG, e, sub3(c, horn));
        }
        // Mouth floor: geniohyoid near the midline, mylohyoid across.
        if r < 0.1 {
            if ay < GG_HALF_WIDTH_CM && c[0] > b0[0] + 0.5 && c[0] < spine[0] + 0.3 {
                add(Muscle::GH, e, along);
            }
            if c[0] > b0[0] + 0.3 && c[0] < spine[0] + 0.8 {
                add(Muscle::MH, e, [0.25, side, 0.0]);
            }
        }
    }
    Muscle::ALL
        .into_iter()
        .filter_map(|m| {
            sets.remove(&m).map(|(elements, fibres)| MuscleSet {
                name: MuscleName {
                    muscle: m,
                    side: None,
                },
                elements,
                fibres,
            })
        })
        .collect()
}

// ---------------------------------------------------------------- obstacles

/// Builds a triangle surface from a grid of points p[a][b], with each
/// triangle wound so that its normal points along `toward(a, b)` (evaluated
/// at the quad's lower corner): the side where the tongue is.
fn grid_surface(
    name: &str,
    p: &[Vec<[f64; 3]>],
    toward: impl Fn(usize, usize) -> [f64; 3],
) -> Obstacle {
    let na = p.len();
    let nb = p[0].len();
    let mut vertices = Vec::with_capacity(na * nb);
    for row in p {
        for q in row {
            vertices.push(scale3(*q, CM));
        }
    }
    let id = |a: usize, b: usize| (a * nb + b) as u32;
    let mut triangles = Vec::new();
    for a in 0..na - 1 {
        for b in 0..nb - 1 {
            let want = toward(a, b);
            for tri in [
                [id(a, b), id(a + 1, b), id(a + 1, b + 1)],
                [id(a, b), id(a + 1, b + 1), id(a, b + 1)],
            ] {
                let v = |i: u32| vertices[i as usize];
                let n = cross3(sub3(v(tri[1]), v(tri[0])), sub3(v(tri[2]), v(tri[0])));
                if dot3(n, n) == 0.0 {
                    continue;
                }
                if dot3(n, want) >= 0.0 {
                    triangles.push(tri);
                } else {
                    triangles.push([tri[0], tri[2], tri[1]]);
                }
            }
        }
    }
    Obstacle {
        name: name.into(),
        vertices,
        triangles,
        thickness: OBSTACLE_THICKNESS,
    }
}

/// Unit direction in the xy plane for the rational parameter q = tan(theta/2):
/// (cos theta, sin theta) without a libm call.
fn rational_dir(q: f64) -> [f64; 3] {
    let d = 1.0 + q * q;
    [(1.0 - q * q) / d, 2.0 * q / d, 0.0]
}

fn build_obstacles(shape: &Shape) -> Vec<Obstacle> {
    let samples = shape.boundary_samples();
    let wall = arch(
        "mandible",
        &samples,
        0.5,
        &[
            (1.0, 2.3, true),
            (0.0, 2.3, false),
            (0.0, 0.0, false),
            (-0.3, -0.3, true),
            (-1.0, -0.3, true),
        ],
    );
    vec![
        palate(shape),
        merge(wall, anterior_floor(shape, &samples)),
        pharynx(&samples),
        arch(
            "upper_teeth",
            &samples,
            0.6,
            &[(1.0, 2.4, false), (0.0, 2.4, false), (0.0, 3.7, false)],
        ),
    ]
}

/// Hard and soft palate: the crowned dorsal surface from the velar region to
/// the tip, widened, offset outward along its normal.
fn palate(shape: &Shape) -> Obstacle {
    let (nu, nv) = (36usize, 20usize);
    let (s0, s1) = (0.3, 1.0);
    let vmax = 1.4;
    let h = 1e-4;
    let mut p = Vec::with_capacity(nu + 1);
    let mut inward = Vec::with_capacity(nu + 1);
    for a in 0..=nu {
        let s = s0 + (s1 - s0) * a as f64 / nu as f64;
        let mut row = Vec::with_capacity(nv + 1);
        let mut row_in = Vec::with_capacity(nv + 1);
        for b in 0..=nv {
            let v = vmax * (2 * b as isize - nv as isize) as f64 / nv as f64;
            let q = shape.point(s, v, 1.0);
            // Tangents by central differences (one-sided at s = 1).
            let ds = sub3(
                shape.point((s + h).min(1.0), v, 1.0),
                shape.point(s - h, v, 1.0),
            );
            let dv = sub3(shape.point(s, v + h, 1.0), shape.point(s, v - h, 1.0));
            let n = unit3(cross3(ds, dv));
            let vv = (v * v).min(1.0);
            let gap = 0.55 + 0.35 * (1.0 - vv);
            row.push(add3(q, scale3(n, gap)));
            row_in.push(scale3(n, -1.0));
        }
        p.push(row);
        inward.push(row_in);
    }
    grid_surface("palate", &p, |a, b| inward[a][b])
}

/// A U-shaped wall around the front and sides of the tongue, `gap` cm outside
/// its plan-view outline. The outline is the support function of the tongue's
/// boundary samples about a centre on the midline: for each direction d the
/// wall passes through C + (h(d) + gap) d, which is at least `gap` from every
/// sample. `profile` lists the cross-section from the outer to the inner end
/// as (offset outward of the wall in cm, z in cm, faces up).
fn arch(name: &str, samples: &[[f64; 3]], gap: f64, profile: &[(f64, f64, bool)]) -> Obstacle {
    let centre = [-1.5, 0.0, 0.0];
    let nq = 48usize;
    let qmax = 1.5; // theta up to 2 atan(1.5) = 112.6 degrees either side
    let mut p = Vec::with_capacity(nq + 1);
    let mut dirs = Vec::with_capacity(nq + 1);
    for a in 0..=nq {
        let q = qmax * (2 * a as isize - nq as isize) as f64 / nq as f64;
        let d = rational_dir(q);
        let h = samples
            .iter()
            .map(|s| dot3(sub3(*s, centre), d))
            .fold(f64::NEG_INFINITY, f64::max);
        let radius = h + gap;
        let row = profile
            .iter()
            .map(|&(w, z, _)| {
                let c = add3(centre, scale3(d, radius + w));
                [c[0], c[1], z]
            })
            .collect::<Vec<_>>();
        p.push(row);
        dirs.push(d);
    }
    grid_surface(name, &p, |a, b| {
        let d = dirs[a];
        let (w0, z0, up) = profile[b];
        let (w1, z1, _) = profile[b + 1];
        if (z1 - z0).abs() >= (w1 - w0).abs() {
            // A wall: the tongue is inward.
            scale3(d, -1.0)
        } else if up {
            [0.0, 0.0, 1.0]
        } else {
            [0.0, 0.0, -1.0]
        }
    })
}

/// Gap between the anterior floor and the base of the free tip, cm.
const FLOOR_GAP_CM: f64 = 0.35;

/// The floor in front of the mental spine, under the free tip: the lingual
/// side of the symphysis and the anterior alveolar process with the
/// sublingual floor on them, which carry the tip. It follows the base
/// profile [`FLOOR_GAP_CM`] below it, from the mental spine forward and
/// across the whole width, a little past the arch's wall so that the two
/// meet; normal up.
fn anterior_floor(shape: &Shape, samples: &[[f64; 3]]) -> Obstacle {
    let x0 = MENTAL_SPINE_X_CM;
    let front = samples
        .iter()
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let x1 = front + 0.5 + 0.3;
    let half = samples
        .iter()
        .map(|p| p[1])
        .fold(f64::NEG_INFINITY, f64::max)
        + 0.8;
    let x_tip = shape.base.at(1.0).0[0];
    let (nx, ny) = (24usize, 24usize);
    let p: Vec<Vec<[f64; 3]>> = (0..=nx)
        .map(|a| {
            let x = x0 + (x1 - x0) * a as f64 / nx as f64;
            let z = shape.base.at(shape.base_s_at_x(x.min(x_tip))).0[1] - FLOOR_GAP_CM;
            (0..=ny)
                .map(|b| {
                    [
                        x,
                        half * (2 * b as isize - ny as isize) as f64 / ny as f64,
                        z,
                    ]
                })
                .collect()
        })
        .collect();
    grid_surface("mandible", &p, |_, _| [0.0, 0.0, 1.0])
}

/// One obstacle made of the triangles of both.
fn merge(mut a: Obstacle, b: Obstacle) -> Obstacle {
    let offset = a.vertices.len() as u32;
    a.vertices.extend(b.vertices);
    a.triangles
        .extend(b.triangles.into_iter().map(|t| t.map(|v| v + offset)));
    a
}

/// The posterior pharyngeal wall, 7 mm behind the root.
fn pharynx(samples: &[[f64; 3]]) -> Obstacle {
    let curve = 0.12;
    let gap = 0.7;
    let x0 = samples
        .iter()
        .map(|s| s[0] - curve * s[1] * s[1])
        .fold(f64::INFINITY, f64::min)
        - gap;
    let (ny, nz) = (16usize, 20usize);
    let (ymax, z0, z1) = (3.0, -1.0, 6.5);
    let mut p = Vec::with_capacity(ny + 1);
    for a in 0..=ny {
        let y = ymax * (2 * a as isize - ny as isize) as f64 / ny as f64;
        let mut row = Vec::with_capacity(nz + 1);
        for b in 0..=nz {
            let z = z0 + (z1 - z0) * b as f64 / nz as f64;
            row.push([x0 + curve * y * y, y, z]);
        }
        p.push(row);
    }
    grid_surface("pharynx", &p, |_, _| [1.0, 0.0, 0.0])
}

// ---------------------------------------------------------------- landmarks

/// Boundary nodes with their outward (area-weighted) normals.
fn boundary_normals(mesh: &Mesh) -> BTreeMap<u32, [f64; 3]> {
    let mut normals: BTreeMap<u32, [f64; 3]> = BTreeMap::new();
    for (_, face) in crate::mesh::boundary_faces(&mesh.elements, None) {
        let p = |i: usize| mesh.nodes[face[i] as usize];
        let nrm = cross3(sub3(p(2), p(0)), sub3(p(3), p(1)));
        for v in face {
            let e = normals.entry(v).or_insert([0.0; 3]);
            *e = add3(*e, nrm);
        }
    }
    normals
}

/// Landmarks of a tongue mesh (this generator's, or one read back from a
/// file): see [`Landmarks`]. Mid-sagittal nodes are those with
/// |y| < 1e-6 of the mesh's length.
pub fn landmarks(mesh: &Mesh) -> Landmarks {
    let (lo, hi) = mesh.bounding_box();
    let tol = 1e-6 * (hi[0] - lo[0]).max(hi[2] - lo[2]);
    let normals = boundary_normals(mesh);
    let mid: Vec<(usize, [f64; 3], [f64; 3])> = normals
        .iter()
        .filter(|(&n, _)| mesh.nodes[n as usize][1].abs() <= tol)
        .map(|(&n, &nrm)| (n as usize, mesh.nodes[n as usize], nrm))
        .collect();
    let best = |key: &dyn Fn(&[f64; 3]) -> f64| -> usize {
        let mut b = (f64::NEG_INFINITY, usize::MAX);
        for &(n, p, _) in &mid {
            let k = key(&p);
            if k > b.0 {
                b = (k, n);
            }
        }
        b.1
    };
    let tip = best(&|p| p[0]);
    let root = best(&|p| -p[0]);
    let dorsum = best(&|p| p[2]);
    let xt = mesh.nodes[tip][0];
    let xr = mesh.nodes[root][0];
    let xb = xt - 0.25 * (xt - xr);
    let mut blade = (f64::INFINITY, dorsum);
    for &(n, p, nrm) in &mid {
        let len = dot3(nrm, nrm).sqrt();
        if len > 0.0 && nrm[2] > 0.5 * len {
            let d = (p[0] - xb).abs();
            if d < blade.0 {
                blade = (d, n);
            }
        }
    }
    let mut left = (f64::NEG_INFINITY, 0usize);
    for (n, p) in mesh.nodes.iter().enumerate() {
        if p[1] > left.0 {
            left = (p[1], n);
        }
    }
    let lp = mesh.nodes[left.1];
    let mirror = mesh
        .nodes
        .iter()
        .position(|p| p[0] == lp[0] && p[1] == -lp[1] && p[2] == lp[2]);
    let right = mirror.unwrap_or_else(|| {
        let mut r = (f64::INFINITY, 0usize);
        for (n, p) in mesh.nodes.iter().enumerate() {
            if p[1] < r.0 {
                r = (p[1], n);
            }
        }
        r.1
    });
    Landmarks {
        tip,
        blade: blade.1,
        dorsum,
        root,
        left_side: left.1,
        right_side: right,
    }
}

// ---------------------------------------------------------------- files

/// Writes the default set into `dir`: `tongue_full.vtu`, `tongue_coarse.vtu`
/// and one OBJ per obstacle (`palate.obj`, `mandible.obj`, `pharynx.obj`,
/// `upper_teeth.obj`; the obstacles do not depend on the resolution).
pub fn write_default_set(dir: &Path) -> Result<(), MeshError> {
    std::fs::create_dir_all(dir).map_err(|source| MeshError::Io {
        file: dir.display().to_string(),
        source,
    })?;
    let mut obstacles = None;
    for res in [Resolution::Full, Resolution::Coarse] {
        let model = try_generate(res)?;
        crate::mesh::vtu::write_mesh(&model.mesh, &dir.join(res.file_name()))?;
        obstacles = Some(model.obstacles);
    }
    for o in obstacles.unwrap_or_default() {
        let path = dir.join(format!("{}.obj", o.name));
        std::fs::write(&path, o.to_obj()).map_err(|source| MeshError::Io {
            file: path.display().to_string(),
            source,
        })?;
    }
    Ok(())
}
