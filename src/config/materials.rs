//! The load-strain curves of member materials, for a member given by its rated strength
//! alone (`rated_strength`, `material`), as designers specify lines and webbing.
//!
//! **Nylon** (the default): the normalised loading curve of nylon parachute webbing and
//! cord, stiffening with load and breaking at 25 % strain - load over breaking strength
//! 0.15 / 0.35 / 0.57 / 0.80 / 1.00 at 5 / 10 / 15 / 20 / 25 % strain. Knacke,
//! *Parachute Recovery Systems Design Manual* (NWC TP 6575, 1992), chapter 6: nylon
//! webbing, tape and cord elongate 20-30 % at break with a load-elongation curve concave
//! up (stiffening); the same shape the shipped inputs give their 9000-lb webbing
//! (`configs/23ft-ribbon.toml`, [handbook]) and their 3000-lb lines. docs/members.md.
//!
//! **Aramid** (Kevlar, `material = "aramid"`): linear to break at 3.6 % strain - load
//! over breaking strength 0.5 / 1.0 at 1.8 / 3.6 %. DuPont, *Kevlar Aramid Fiber
//! Technical Guide* (H-77848): Kevlar 29 yarn breaks at 3.6 % elongation, its
//! stress-strain curve nearly straight to break (no yield, unlike nylon's). [assumed]:
//! the cord or webbing as its yarn - a braid's construction stretch, which can add a
//! percent or two at low load, is not in it; give the member's own `load_strain` from
//! its maker's data where it is known.

use super::file::LoadStrainSpec;
use super::quantity::Quantity;

/// The material a member given by its rated strength takes without `material`.
pub const DEFAULT: &str = "nylon";

/// A material's loading curve: `(strain, load / breaking strength)` from slack to break.
pub struct Material {
    pub name: &'static str,
    pub curve: &'static [(f64, f64)],
}

const MATERIALS: [Material; 2] = [
    Material {
        name: "nylon",
        curve: &[
            (0.0, 0.0),
            (0.05, 0.15),
            (0.10, 0.35),
            (0.15, 0.57),
            (0.20, 0.80),
            (0.25, 1.00),
        ],
    },
    Material {
        name: "aramid",
        curve: &[(0.0, 0.0), (0.018, 0.5), (0.036, 1.0)],
    },
];

/// The material of that name.
pub fn find(name: &str) -> Option<&'static Material> {
    MATERIALS.iter().find(|m| m.name == name)
}

/// The known materials' names.
pub fn names() -> Vec<&'static str> {
    MATERIALS.iter().map(|m| m.name).collect()
}

impl Material {
    /// The loading curve of one member of breaking strength `rated_n` (N): the last
    /// point is the break.
    pub fn load_strain(&self, rated_n: f64) -> LoadStrainSpec {
        self.curve
            .iter()
            .map(|&(e, f)| (Quantity(e), Quantity(f * rated_n)))
            .collect()
    }
}
