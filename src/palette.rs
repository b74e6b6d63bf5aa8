//! The project's colours, in one place: one per fleet (every credit module and reference
//! fleet, the same in every figure and recording) and one per robot id (the same in every fleet
//! and view). Colours are RGB triples.

use crate::scenario::CreditKind;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// The colour of a fleet by its name: a credit module (`CreditKind::name`), a reference fleet
/// (`heuristic`, `always-pick`, `pick-or-park`, `random`, `planner`) or the chapter's learner
/// (`running-mean`). Modules get saturated colours, reference fleets greys and dark tones, so a
/// reference line never reads as a learner. Unknown names are mid grey.
pub fn fleet(name: &str) -> Rgb {
    if let Ok(kind) = name.parse::<CreditKind>() {
        return module(kind);
    }
    match name {
        "heuristic" => [0, 0, 0],
        "always-pick" => [110, 110, 110],
        "pick-or-park" => [160, 160, 160],
        "random" => [190, 170, 140],
        "planner" => [70, 50, 30],
        "running-mean" => [188, 189, 34],
        _ => [128, 128, 128],
    }
}

/// `rgb` as drawn on a dark background (rerun's viewer): the colours too dark to see there
/// (the heuristic's black, the planner's brown) become their light counterparts; the others
/// are unchanged, so a fleet keeps its colour between the figures and the recording.
pub fn on_dark([r, g, b]: Rgb) -> Rgb {
    let luminance = 0.2126 * f64::from(r) + 0.7152 * f64::from(g) + 0.0722 * f64::from(b);
    match luminance < 70.0 {
        true => [255 - r / 2, 255 - g / 2, 255 - b / 2],
        false => [r, g, b],
    }
}

/// The colour of a credit module.
pub fn module(kind: CreditKind) -> Rgb {
    match kind {
        CreditKind::Shared => [31, 119, 180],
        CreditKind::SharedTd => [23, 190, 207],
        CreditKind::Coma => [214, 39, 40],
        CreditKind::Difference => [44, 160, 44],
        CreditKind::Aristocrat => [140, 86, 75],
        CreditKind::Shapley => [148, 103, 189],
        CreditKind::Mappo => [255, 127, 14],
        CreditKind::Ippo => [255, 187, 120],
        CreditKind::Vdn => [227, 119, 194],
        CreditKind::Qmix => [120, 30, 110],
        CreditKind::ShapleyQ => [197, 176, 213],
    }
}

/// Twelve colours for robot ids, distinct from each other and from the state colours' red
/// (freeloader) and greys; ids past twelve repeat them.
const ROBOTS: [Rgb; 12] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [23, 190, 207],
    [188, 189, 34],
    [57, 59, 121],
    [99, 121, 57],
    [140, 109, 49],
    [123, 65, 115],
];

/// The colour of robot `id`, the same in every fleet and view.
pub fn robot(id: usize) -> Rgb {
    ROBOTS[id % ROBOTS.len()]
}

/// `#RRGGBB`, as SVG writes colours.
pub fn hex(c: Rgb) -> String {
    format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_fleet_has_its_own_colour() {
        let mut names: Vec<&str> = CreditKind::ALL.iter().map(|k| k.name()).collect();
        names.extend([
            "heuristic",
            "always-pick",
            "pick-or-park",
            "random",
            "planner",
            "running-mean",
        ]);
        let colours: Vec<Rgb> = names.iter().map(|n| fleet(n)).collect();
        for (i, a) in colours.iter().enumerate() {
            assert_ne!(*a, [128, 128, 128], "{} has the unknown colour", names[i]);
            for (j, b) in colours.iter().enumerate().skip(i + 1) {
                assert_ne!(a, b, "{} and {} share a colour", names[i], names[j]);
            }
        }
    }

    #[test]
    fn robots_keep_their_colour_and_neighbours_differ() {
        for id in 0..64 {
            assert_eq!(robot(id), robot(id));
            assert_ne!(robot(id), robot(id + 1));
        }
    }
}
