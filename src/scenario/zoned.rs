//! Warehouses in zones: each zone a copy of one small warehouse's floor (its racks, pick
//! faces, pack station with its drop points, charging pads and eight start cells), laid side
//! by side in a grid with aisles where the small warehouse had walls. A scenario's `[zones]`
//! with the same grid makes each zone's robots work its own orders, drop points and pads
//! (results/zoned_scaling.sh measures how close that keeps the task to the small warehouse's).

use std::fmt::Write as _;

/// A zoned map of `columns` x `rows` zones cut from `template`, a layout whose outer ring is
/// wall (`#`) or pack station (`=`): each zone is the template inside its top and bottom wall
/// rows, its side walls turned to aisle cells (its pack station kept), and only the first row
/// of robot starts (so a zone has as many starts as the template's first start row). The
/// result has one wall ring around the whole. `header` lines are written first as comments.
///
/// `zoned_layout(warehouse8, 4, 4, ..)` is the layout of `warehouse128`.
pub fn zoned_layout(template: &str, columns: usize, rows: usize, header: &[String]) -> String {
    let map: Vec<Vec<char>> = template
        .lines()
        .filter(|l| !l.starts_with(';') && !l.trim().is_empty())
        .map(|l| l.trim_end().chars().collect())
        .collect();
    // The zone: the template's rows inside its top and bottom walls, its side walls turned to
    // aisle (its pack station kept), and only the first row of robot starts.
    let inner = &map[1..map.len() - 1];
    let first_start_row = inner.iter().position(|r| r.contains(&'S'));
    let zone: Vec<Vec<char>> = inner
        .iter()
        .enumerate()
        .map(|(k, row)| {
            let last = row.len() - 1;
            row.iter()
                .enumerate()
                .map(|(c, &ch)| match ch {
                    '#' if c == 0 || c == last => '.',
                    'S' if Some(k) != first_start_row => '.',
                    other => other,
                })
                .collect()
        })
        .collect();
    let width = zone[0].len() * columns + 2;
    let mut out = String::new();
    for line in header {
        let _ = writeln!(out, "; {line}");
    }
    let wall: String = "#".repeat(width);
    let _ = writeln!(out, "{wall}");
    for _ in 0..rows {
        for zone_row in &zone {
            out.push('#');
            for _ in 0..columns {
                out.extend(zone_row.iter());
            }
            out.push('#');
            out.push('\n');
        }
    }
    let _ = writeln!(out, "{wall}");
    out
}

/// The shipped zoned layouts (`assets/layouts/NAME.txt`): name, zone columns, zone rows.
pub const ZONED: &[(&str, usize, usize)] = &[
    ("warehouse16-zoned", 2, 1),
    ("warehouse32-zoned", 2, 2),
    ("warehouse64", 4, 2),
    ("warehouse128", 4, 4),
    ("warehouse256", 8, 4),
    ("warehouse512", 8, 8),
    ("warehouse1024", 16, 8),
];

/// The comment lines a shipped zoned layout starts with.
pub fn header(name: &str, columns: usize, rows: usize) -> Vec<String> {
    vec![
        format!(
            "{name}: {} zones ({columns} x {rows}), each warehouse8's floor with its pack station, four pads and eight starts.",
            columns * rows
        ),
        "Made by fleetcredit::scenario::zoned::zoned_layout from assets/layouts/warehouse8.txt (a test checks it).".into(),
        "Legend: # wall, . floor, R rack, P pick face, = pack station, D drop point, C charging pad, S robot start.".into(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Layout;

    fn warehouse8() -> String {
        let dir = crate::checkout();
        std::fs::read_to_string(dir.join("assets/layouts/warehouse8.txt")).unwrap()
    }

    #[test]
    fn a_zoned_map_has_every_zones_goals_and_eight_starts_a_zone() {
        let one = Layout::parse(&warehouse8()).unwrap();
        for (columns, rows) in [(1, 1), (2, 2), (4, 2)] {
            let zones = columns * rows;
            let map = Layout::parse(&zoned_layout(&warehouse8(), columns, rows, &[])).unwrap();
            assert_eq!(map.pick_faces.len(), zones * one.pick_faces.len());
            assert_eq!(map.drop_points.len(), zones * one.drop_points.len());
            assert_eq!(map.charging_pads.len(), zones * one.charging_pads.len());
            assert_eq!(map.robot_starts.len(), zones * 8);
            map.check_usable(zones * 8, &crate::scenario::ZoneGrid { columns, rows })
                .unwrap();
        }
    }

    /// The shipped zoned layouts are what the generator makes of warehouse8.
    #[test]
    fn the_shipped_zoned_layouts_are_the_generators() {
        let dir = crate::checkout().join("assets/layouts");
        for (name, columns, rows) in ZONED {
            let path = dir.join(format!("{name}.txt"));
            let made = zoned_layout(
                &warehouse8(),
                *columns,
                *rows,
                &header(name, *columns, *rows),
            );
            // FLEETCREDIT_BLESS=1 writes the maps instead of comparing.
            if std::env::var("FLEETCREDIT_BLESS").is_ok_and(|v| v == "1") {
                std::fs::write(&path, &made).unwrap();
            }
            let shipped = std::fs::read_to_string(&path).unwrap();
            assert_eq!(shipped, made, "{name}");
        }
    }
}
