//! Any text as a layout map, for fleets of 1 to 4 robots on 1 to 3 x 1 to 2 zones: a located
//! error or a usable layout whose navigation graph builds, never a panic.
#![no_main]

use fleetcredit::scenario::{Layout, ZoneGrid};
use fleetcredit::sim::NavGrid;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&robots, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let Ok(layout) = Layout::parse(text) else {
        return;
    };
    let zones = ZoneGrid {
        columns: 1 + (robots as usize >> 2) % 3,
        rows: 1 + (robots as usize >> 4) % 2,
    };
    if layout.check_usable(1 + robots as usize % 4, &zones).is_ok() {
        let grid = NavGrid::new(&layout, &zones);
        let _ = grid.diameter_m();
        let _ = layout.solid_rects();
    }
});
