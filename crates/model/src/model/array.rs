//! The IRS's uniform planar array: its elements, and its response
//! toward a point in the paper's far-field (plane-wave) model or the exact (near-field) one.

use num_complex::Complex64;

use crate::geometry::distance;
use crate::scenario::{IrsChannel, Scenario};

/// The IRS: a uniform planar array in the x–z plane, element i = i_x · M_z + i_z at
/// `position − (i_x·d, 0, i_z·d)`.
#[derive(Clone, Debug)]
pub struct IrsArray {
    /// Reference point q_r (element (0, 0), a corner of the array), in m.
    pub position: [f64; 3],
    /// Elements along x, M_x.
    pub elements_x: usize,
    /// Elements along z, M_z.
    pub elements_z: usize,
    /// Element spacing d, in m.
    pub spacing_m: f64,
    /// Carrier wavelength λ, in m.
    pub wavelength_m: f64,
    /// Plane wave or exact per-element distances.
    pub channel: IrsChannel,
}

impl IrsArray {
    /// The array of `scenario`.
    pub fn of(scenario: &Scenario) -> IrsArray {
        IrsArray {
            position: scenario.irs_position,
            elements_x: scenario.irs_elements_x as usize,
            elements_z: scenario.irs_elements_z as usize,
            spacing_m: scenario.irs_spacing_m,
            wavelength_m: scenario.wavelength_m,
            channel: scenario.irs_channel,
        }
    }

    /// Number of elements M = M_x · M_z (0 means no IRS).
    pub fn elements(&self) -> usize {
        self.elements_x * self.elements_z
    }

    /// Position of element (i_x, i_z): `position − (i_x·d, 0, i_z·d)`, in m.
    pub fn element(&self, ix: usize, iz: usize) -> [f64; 3] {
        let r = &self.position;
        [
            r[0] - ix as f64 * self.spacing_m,
            r[1],
            r[2] - iz as f64 * self.spacing_m,
        ]
    }

    /// Distance from `p` to the array's rectangle (its elements' convex hull), in m: a lower
    /// bound on the distance to every element.
    pub fn distance_to_array(&self, p: &[f64; 3]) -> f64 {
        crate::geometry::distance_to_array(
            &self.position,
            self.elements_x,
            self.elements_z,
            self.spacing_m,
            p,
        )
    }

    /// The largest `|a(p)[i]| = D / d_i` over the elements: 1 in the far field, at most
    /// D / [`distance_to_array`](Self::distance_to_array) in the near field.
    pub fn amplitude_bound(&self, p: &[f64; 3]) -> f64 {
        match self.channel {
            IrsChannel::FarField => 1.0,
            IrsChannel::NearField => {
                let gap = self.distance_to_array(p);
                if gap > 0.0 {
                    (distance(p, &self.position) / gap).max(1.0)
                } else {
                    f64::INFINITY
                }
            }
        }
    }

    /// The array's response toward `p` relative to the reference distance D = ‖p − q_r‖,
    /// written into `out` (M entries); returns D in m. The link of element i is then
    /// `√ρ / D · out[i]` (docs/model.md, "Element indexing and the far-field response", and
    /// "Near field"):
    /// - far field: `out[i] = exp(−j2πD/λ) · exp(−j2πd(i_x φ_x + i_z φ_z)/λ)`;
    /// - near field: `out[i] = (D / d_i) · exp(−j2π d_i/λ)`, d_i = ‖p − e_i‖ exactly.
    pub fn response(&self, p: &[f64; 3], out: &mut [Complex64]) -> f64 {
        debug_assert_eq!(out.len(), self.elements());
        match self.channel {
            IrsChannel::FarField => self.plane_wave(p, out),
            IrsChannel::NearField => self.spherical_wave(p, out),
        }
    }

    fn plane_wave(&self, p: &[f64; 3], out: &mut [Complex64]) -> f64 {
        let r = &self.position;
        let dist = distance(p, r);
        let phi_x = (p[0] - r[0]) / dist;
        let phi_z = (p[2] - r[2]) / dist;
        let k = 2.0 * std::f64::consts::PI / self.wavelength_m;
        let common = Complex64::from_polar(1.0, -k * dist);
        let step_x = -k * self.spacing_m * phi_x;
        let step_z = -k * self.spacing_m * phi_z;
        // u_x ⊗ u_z, built from the two factors: M products, M_x + M_z exponentials.
        let u_z: Vec<Complex64> = (0..self.elements_z)
            .map(|iz| Complex64::from_polar(1.0, step_z * iz as f64))
            .collect();
        for (ix, row) in out.chunks_exact_mut(self.elements_z).enumerate() {
            let ux = common * Complex64::from_polar(1.0, step_x * ix as f64);
            for (slot, uz) in row.iter_mut().zip(&u_z) {
                *slot = ux * uz;
            }
        }
        dist
    }

    /// Each element's own distance, in f64: 2π d_i/λ is a few thousand rad at 100 m, and
    /// f64 keeps its error near 1e-12 rad.
    fn spherical_wave(&self, p: &[f64; 3], out: &mut [Complex64]) -> f64 {
        let dist = distance(p, &self.position);
        let k = 2.0 * std::f64::consts::PI / self.wavelength_m;
        for (ix, row) in out.chunks_exact_mut(self.elements_z).enumerate() {
            for (iz, slot) in row.iter_mut().enumerate() {
                let d_i = distance(p, &self.element(ix, iz));
                *slot = Complex64::from_polar(dist / d_i, -k * d_i);
            }
        }
        dist
    }
}
