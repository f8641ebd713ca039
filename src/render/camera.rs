//! Orthographic cameras in the head frame (x forward, y to the subject's
//! left, z up), as anatomical figures use them.

use super::geometry::{cross3, dot, norm};

/// The preset views.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Seen from the subject's right, cut at the mid-sagittal plane: the
    /// left half (y >= 0) is kept and its cut face looks at the camera;
    /// anterior to the right of the image.
    Sagittal,
    /// Front view (from anterior), the subject's left on the image's right.
    Front,
    /// The whole tongue seen from the subject's right, no cut.
    Lateral,
    /// From above, anterior up in the image.
    Top,
    /// From the right, in front and above.
    Oblique,
}

impl View {
    pub const ALL: [View; 5] = [
        View::Sagittal,
        View::Front,
        View::Lateral,
        View::Top,
        View::Oblique,
    ];

    pub fn name(self) -> &'static str {
        match self {
            View::Sagittal => "sagittal",
            View::Front => "front",
            View::Lateral => "lateral",
            View::Top => "top",
            View::Oblique => "oblique",
        }
    }

    pub fn parse(s: &str) -> Option<View> {
        View::ALL
            .into_iter()
            .find(|v| v.name().eq_ignore_ascii_case(s.trim()))
    }

    /// Whether this view cuts at the mid-sagittal plane.
    pub fn cuts(self) -> bool {
        self == View::Sagittal
    }

    /// The camera of the preset.
    pub fn camera(self) -> Camera {
        let (azimuth_deg, elevation_deg) = match self {
            View::Sagittal | View::Lateral => (-90.0, 0.0),
            View::Front => (0.0, 0.0),
            View::Top => (0.0, 90.0),
            View::Oblique => (-55.0, 25.0),
        };
        Camera {
            azimuth_deg,
            elevation_deg,
            up: if self == View::Top {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 0.0, 1.0]
            },
            zoom: 1.0,
        }
    }
}

impl std::str::FromStr for View {
    type Err = String;
    fn from_str(s: &str) -> Result<View, String> {
        View::parse(s)
            .ok_or_else(|| format!("unknown view '{s}' (sagittal, front, lateral, top or oblique)"))
    }
}

/// Where the camera looks from: the eye lies at azimuth (from +x toward +y)
/// and elevation (toward +z) seen from the scene's centre; `up` is the
/// direction that points up in the image (projected); `zoom` > 1 magnifies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
    pub up: [f64; 3],
    pub zoom: f64,
}

/// A camera fitted to a scene: world to normalised device coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    pub right: [f64; 3],
    pub up: [f64; 3],
    /// Viewing direction (from the eye into the scene).
    pub forward: [f64; 3],
    pub centre: [f64; 2],
    pub half: [f64; 2],
    pub depth: (f64, f64),
}

impl Camera {
    /// Unit basis (right, up, forward).
    pub fn basis(&self) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let (a, e) = (
            self.azimuth_deg.to_radians(),
            self.elevation_deg.to_radians(),
        );
        let to_eye = [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()];
        let f = [-to_eye[0], -to_eye[1], -to_eye[2]];
        let mut r = cross3(f, self.up);
        if norm(r) < 1e-6 {
            r = cross3(f, [1.0, 0.0, 0.0]);
        }
        let l = norm(r);
        let r = [r[0] / l, r[1] / l, r[2] / l];
        let u = cross3(r, f);
        (r, u, f)
    }

    /// Fits the camera so that `frame_points` fill the viewport of the given
    /// aspect (width / height) with a margin, and `depth_points` all lie
    /// between the near and far planes.
    pub fn fit(
        &self,
        frame_points: impl Iterator<Item = [f64; 3]>,
        depth_points: impl Iterator<Item = [f64; 3]>,
        aspect: f64,
    ) -> Projection {
        let (r, u, f) = self.basis();
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in frame_points {
            let q = [dot(r, p), dot(u, p)];
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        if !lo[0].is_finite() {
            lo = [-1.0, -1.0];
            hi = [1.0, 1.0];
        }
        let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        let mut half = [0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1])];
        let margin = 1.08 / self.zoom.max(1e-6);
        half = [half[0].max(1e-9) * margin, half[1].max(1e-9) * margin];
        if half[0] / half[1] < aspect {
            half[0] = half[1] * aspect;
        } else {
            half[1] = half[0] / aspect;
        }
        let mut zmin = f64::INFINITY;
        let mut zmax = f64::NEG_INFINITY;
        for p in depth_points {
            let z = dot(f, p);
            zmin = zmin.min(z);
            zmax = zmax.max(z);
        }
        if !zmin.is_finite() {
            zmin = -1.0;
            zmax = 1.0;
        }
        let pad = 0.05 * (zmax - zmin).max(1e-6);
        Projection {
            right: r,
            up: u,
            forward: f,
            centre,
            half,
            depth: (zmin - pad, zmax + pad),
        }
    }
}

impl Projection {
    /// Column-major 4x4: ndc.x = (r.p - cx) / hx, ndc.y = (u.p - cy) / hy,
    /// depth = (f.p - near) / (far - near) in [0, 1].
    pub fn matrix(&self) -> [[f32; 4]; 4] {
        let (near, far) = self.depth;
        let dz = far - near;
        let rows = [
            [
                self.right[0] / self.half[0],
                self.right[1] / self.half[0],
                self.right[2] / self.half[0],
                -self.centre[0] / self.half[0],
            ],
            [
                self.up[0] / self.half[1],
                self.up[1] / self.half[1],
                self.up[2] / self.half[1],
                -self.centre[1] / self.half[1],
            ],
            [
                self.forward[0] / dz,
                self.forward[1] / dz,
                self.forward[2] / dz,
                -near / dz,
            ],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let mut m = [[0.0f32; 4]; 4];
        for (c, col) in m.iter_mut().enumerate() {
            for (r, v) in col.iter_mut().enumerate() {
                *v = rows[r][c] as f32;
            }
        }
        m
    }

    /// Depth along the view (larger is farther).
    pub fn depth_of(&self, p: [f64; 3]) -> f64 {
        dot(self.forward, p)
    }

    /// Pixel of a world point in a viewport (x right, y down).
    pub fn to_pixel(&self, p: [f64; 3], vp: super::Rect) -> [f64; 2] {
        let nx = (dot(self.right, p) - self.centre[0]) / self.half[0];
        let ny = (dot(self.up, p) - self.centre[1]) / self.half[1];
        [
            vp.x as f64 + 0.5 * (nx + 1.0) * vp.width as f64,
            vp.y as f64 + 0.5 * (1.0 - ny) * vp.height as f64,
        ]
    }
}
