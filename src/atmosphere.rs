//! US Standard Atmosphere 1976, -5 km to 86 km geometric altitude (the seven lower
//! layers, temperature linear in geopotential altitude; the standard's own tables start
//! its lowest layer at -5 km), or a constant density. A run asking it outside that
//! range is an error (`covers`), not an extrapolation.
//!
//! Hand-written: it is a seven-row table and two closed forms, and the model needs the
//! density *gradient* (for the apparent-mass rates) which the atmosphere crates do not
//! expose.

/// Air properties at one altitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Air {
    pub density_kg_m3: f64,
    /// d(rho)/dh along geometric altitude, kg/m^4.
    pub density_gradient_kg_m4: f64,
    pub speed_of_sound_m_s: f64,
    pub temperature_k: f64,
    pub pressure_pa: f64,
}

/// The atmosphere a run flies through.
#[derive(Debug, Clone, PartialEq)]
pub enum Atmosphere {
    Standard1976(Us76),
    /// Constant density (0 is a vacuum); temperature and speed of sound of sea level.
    Constant {
        density_kg_m3: f64,
    },
}

/// Geometric altitudes the 1976 standard is used over, m.
pub const US76_RANGE_M: (f64, f64) = (-5_000.0, 86_000.0);

impl Atmosphere {
    /// Whether the atmosphere describes geometric altitude `h_m` (a constant density
    /// describes every altitude).
    #[inline(always)]
    pub fn covers(&self, h_m: f64) -> bool {
        match self {
            Atmosphere::Standard1976(_) => (US76_RANGE_M.0..=US76_RANGE_M.1).contains(&h_m),
            Atmosphere::Constant { .. } => true,
        }
    }

    /// Air at geometric altitude `h_m` (always inlined, with `Us76::at`: the right-hand
    /// side's inner stages use density and its gradient only, and the rest is then not
    /// computed; measured, `cargo bench --bench evaluation`).
    #[inline(always)]
    pub fn at(&self, h_m: f64) -> Air {
        match self {
            Atmosphere::Standard1976(a) => a.at(h_m),
            Atmosphere::Constant { density_kg_m3 } => Air {
                density_kg_m3: *density_kg_m3,
                density_gradient_kg_m4: 0.0,
                speed_of_sound_m_s: (GAMMA * R_AIR * T0).sqrt(),
                temperature_k: T0,
                pressure_pa: density_kg_m3 * R_AIR * T0,
            },
        }
    }
}

const R_STAR: f64 = 8.314_32; // J/(mol K), the 1976 standard's value
const M0: f64 = 0.028_964_4; // kg/mol
const R_AIR: f64 = R_STAR / M0;
const G0: f64 = 9.806_65;
const R_EARTH: f64 = 6_356_766.0; // m, the standard's effective radius
const GAMMA: f64 = 1.4;
const T0: f64 = 288.15;
const P0: f64 = 101_325.0;
/// Base geopotential altitude (m) and lapse rate (K/m) of each layer.
const LAYERS: [(f64, f64); 7] = [
    (0.0, -0.0065),
    (11_000.0, 0.0),
    (20_000.0, 0.001),
    (32_000.0, 0.0028),
    (47_000.0, 0.0),
    (51_000.0, -0.0028),
    (71_000.0, -0.002),
];
/// Top of the model: 86 km geometric = 84 852 m geopotential.
const H_TOP: f64 = 84_852.0;

/// The 1976 standard with its layer base temperatures and pressures worked out once, and
/// density tabulated for the right-hand side.
#[derive(Debug, Clone, PartialEq)]
pub struct Us76 {
    base_t: [f64; 7],
    base_p: [f64; 7],
}

const TABLE_DH: f64 = 10.0;
const TABLE_TOP: f64 = 86_000.0;
/// Intervals of the table, 0 to 86 km.
const INTERVALS: usize = (TABLE_TOP / TABLE_DH) as usize;
/// Intervals per chunk: the table is built a chunk at a time, when a run first flies
/// through it (a run crosses a few hundred metres of its 86 km; building all of it cost
/// a `powf` per row, about half a millisecond per process).
const CHUNK: usize = 64;

/// Per interval of a chunk of the table: the cubic of density in the interval's local
/// coordinate t in [0, 1] (Hermite: rho and d(rho)/dh of the nodes at its ends), lowest
/// coefficient first, and the speed of sound at its start and its rise over it; and which
/// intervals hold a layer boundary (evaluated in closed form there).
#[derive(Debug)]
struct Chunk {
    rows: [[f64; 6]; CHUNK],
    kink: [bool; CHUNK],
}

/// The table, shared by every run of the process (the standard is one).
static CHUNKS: [std::sync::OnceLock<Chunk>; INTERVALS.div_ceil(CHUNK)] =
    [const { std::sync::OnceLock::new() }; INTERVALS.div_ceil(CHUNK)];

impl Default for Us76 {
    fn default() -> Self {
        Self::new()
    }
}

impl Us76 {
    /// The standard: the base temperature and pressure of every layer.
    pub fn new() -> Us76 {
        let mut base_t = [T0; 7];
        let mut base_p = [P0; 7];
        for i in 1..7 {
            let (hb, lapse) = LAYERS[i - 1];
            let dh = LAYERS[i].0 - hb;
            base_t[i] = base_t[i - 1] + lapse * dh;
            base_p[i] = layer_pressure(base_p[i - 1], base_t[i - 1], lapse, dh);
        }
        Us76 { base_t, base_p }
    }

    /// Chunk `k` of the table, from the closed forms.
    #[cold]
    fn chunk(&self, k: usize) -> Chunk {
        let first = k * CHUNK;
        let nodes: [Air; CHUNK + 1] =
            std::array::from_fn(|j| self.exact((first + j) as f64 * TABLE_DH));
        let rows = std::array::from_fn(|j| {
            let (a, b) = (nodes[j], nodes[j + 1]);
            let (y0, y1) = (a.density_kg_m3, b.density_kg_m3);
            let (m0, m1) = (
                a.density_gradient_kg_m4 * TABLE_DH,
                b.density_gradient_kg_m4 * TABLE_DH,
            );
            [
                y0,
                m0,
                3.0 * (y1 - y0) - 2.0 * m0 - m1,
                2.0 * (y0 - y1) + m0 + m1,
                a.speed_of_sound_m_s,
                b.speed_of_sound_m_s - a.speed_of_sound_m_s,
            ]
        });
        let kink = std::array::from_fn(|j| {
            let i = first + j;
            // The top of the model (86 km) is a kink too.
            i == INTERVALS - 1
                || LAYERS[1..].iter().any(|l| {
                    let h = R_EARTH * l.0 / (R_EARTH - l.0);
                    (h / TABLE_DH) as usize == i
                })
        });
        Chunk { rows, kink }
    }

    /// Air at geometric altitude `h_m`: cubic Hermite interpolation of density (with its
    /// exact slope at the nodes; relative error below 1e-9, checked in the tests) and
    /// linear of the speed of sound inside 0-86 km; the closed form outside, and in the
    /// intervals holding a layer boundary (where the gradient has a kink).
    #[inline(always)]
    pub fn at(&self, h_m: f64) -> Air {
        let x = h_m * (1.0 / TABLE_DH);
        if !(0.0..INTERVALS as f64).contains(&x) {
            return self.exact(h_m);
        }
        let i = x as usize;
        let (k, j) = (i / CHUNK, i % CHUNK);
        let chunk = CHUNKS[k].get_or_init(|| self.chunk(k));
        if chunk.kink[j] {
            return self.exact(h_m);
        }
        let t = x - i as f64;
        let c = &chunk.rows[j];
        let rho = c[0] + t * (c[1] + t * (c[2] + t * c[3]));
        let drho = (c[1] + t * (2.0 * c[2] + t * 3.0 * c[3])) * (1.0 / TABLE_DH);
        let a = c[4] + t * c[5];
        let temperature_k = a * a * (1.0 / (GAMMA * R_AIR));
        Air {
            density_kg_m3: rho,
            density_gradient_kg_m4: drho,
            speed_of_sound_m_s: a,
            temperature_k,
            pressure_pa: rho * R_AIR * temperature_k,
        }
    }

    /// Air at geometric altitude `h_m` from the closed forms; below 0 the lowest layer is
    /// extended, above 86 km the top layer (the model is not meant for either; the run
    /// records `h`).
    #[inline(never)]
    pub fn exact(&self, h_m: f64) -> Air {
        let hg = R_EARTH * h_m / (R_EARTH + h_m); // geopotential altitude
        let dhg_dh = (R_EARTH / (R_EARTH + h_m)).powi(2);
        let hg = hg.min(H_TOP);
        let i = LAYERS.iter().rposition(|l| hg >= l.0).unwrap_or(0);
        let (hb, lapse) = LAYERS[i];
        let dh = hg - hb;
        let t = self.base_t[i] + lapse * dh;
        let p = layer_pressure(self.base_p[i], self.base_t[i], lapse, dh);
        let rho = p / (R_AIR * t);
        // d(rho)/d(hg) = rho * (dp/p - dT/T) = rho * (-g0/(R T) - lapse/T)
        let drho_dhg = rho * (-G0 / (R_AIR * t) - lapse / t);
        Air {
            density_kg_m3: rho,
            density_gradient_kg_m4: drho_dhg * dhg_dh,
            speed_of_sound_m_s: (GAMMA * R_AIR * t).sqrt(),
            temperature_k: t,
            pressure_pa: p,
        }
    }
}

fn layer_pressure(pb: f64, tb: f64, lapse: f64, dh: f64) -> f64 {
    if lapse == 0.0 {
        pb * (-G0 * dh / (R_AIR * tb)).exp()
    } else {
        pb * (tb / (tb + lapse * dh)).powf(G0 / (R_AIR * lapse))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values from the printed tables of NOAA/NASA/USAF, U.S. Standard Atmosphere 1976.
    #[test]
    fn matches_printed_tables() {
        let a = Us76::new();
        let cases = [
            // geometric m, T K, p Pa, rho kg/m^3
            (0.0, 288.15, 101_325.0, 1.2250),
            (1_000.0, 281.651, 89_876.0, 1.1117),
            (5_000.0, 255.676, 54_048.0, 0.73643),
            (11_000.0, 216.774, 22_700.0, 0.36480),
            (20_000.0, 216.650, 5_529.3, 0.088_910),
            (32_000.0, 228.490, 889.06, 0.013_555),
            (50_000.0, 270.650, 79.779, 1.0269e-3),
            (80_000.0, 198.639, 1.0524, 1.8458e-5),
        ];
        for (h, t, p, rho) in cases {
            let air = a.at(h);
            assert!(
                (air.temperature_k - t).abs() < 0.01,
                "T at {h}: {}",
                air.temperature_k
            );
            assert!(
                (air.pressure_pa / p - 1.0).abs() < 2e-4,
                "p at {h}: {}",
                air.pressure_pa
            );
            assert!(
                (air.density_kg_m3 / rho - 1.0).abs() < 3e-4,
                "rho at {h}: {}",
                air.density_kg_m3
            );
        }
        assert!((a.at(0.0).speed_of_sound_m_s - 340.294).abs() < 0.01);
    }

    #[test]
    fn the_table_matches_the_closed_form() {
        let a = Us76::new();
        // Through the layer boundaries too (their intervals use the closed form).
        for i in 0..20_000 {
            let h = i as f64 * 4.2999;
            let (t, e) = (a.at(h), a.exact(h));
            assert!(
                (t.density_kg_m3 / e.density_kg_m3 - 1.0).abs() < 1e-9,
                "{h}"
            );
            assert!(
                (t.density_gradient_kg_m4 / e.density_gradient_kg_m4 - 1.0).abs() < 1e-6,
                "{h}"
            );
            assert!(
                (t.speed_of_sound_m_s - e.speed_of_sound_m_s).abs() < 1e-3,
                "{h}"
            );
        }
    }

    #[test]
    fn density_gradient_is_the_derivative_of_density() {
        let a = Us76::new();
        for h in [100.0, 3_000.0, 15_000.0, 25_000.0, 40_000.0, 60_000.0] {
            let d = 0.5;
            let fd = (a.at(h + d).density_kg_m3 - a.at(h - d).density_kg_m3) / (2.0 * d);
            let an = a.at(h).density_gradient_kg_m4;
            assert!((fd / an - 1.0).abs() < 1e-6, "at {h}: {fd} vs {an}");
        }
    }
}
