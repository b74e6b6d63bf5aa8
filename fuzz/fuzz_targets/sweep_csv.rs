//! Any text as a sweep CSV row, and any file as a sweep CSV to resume: a clean error or rows
//! whose figures are possible, never a panic; a file refused is left as it was.
#![no_main]

use fleetcredit::jobs::sweep_csv::{RunsOf, SweepCsv, parse_row, row_line};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(row) = parse_row(text.trim_end()) {
        // A row read back is written back to the same row.
        assert!(row.orders_per_hour.is_finite() && row.orders_per_hour >= 0.0);
        assert!(row.idle_fractions.iter().all(|f| (0.0..=1.0).contains(f)));
        let again = parse_row(row_line(&row).trim_end()).expect("a written row reads back");
        assert_eq!(again.module, row.module);
    }
    let path = std::env::temp_dir().join(format!("fleetcredit-fuzz-{}.csv", std::process::id()));
    std::fs::write(&path, data).expect("a temporary file");
    let of = RunsOf {
        scenario: "warehouse8".into(),
        version: 2,
        settings: "9b2002000fc6e600".into(),
    };
    if SweepCsv::open(&path, &of).is_err() {
        assert_eq!(
            std::fs::read(&path).expect("still there"),
            data,
            "a refused file is kept"
        );
    }
    let _ = std::fs::remove_file(&path);
});
