//! The scenarios, experiments and layouts this repository ships, compiled in, so a binary or a
//! Python wheel away from the source tree runs `--scenario warehouse8` as the repository does.
//! Their paths live under the pseudo folder [`ROOT`]: `<bundled>/scenarios/warehouse8.toml`,
//! whose layout `../assets/layouts/warehouse8.txt` resolves within the bundle as on disk.
//! A file on disk always wins: `NAME`, then `scenarios/NAME.toml` in the working directory,
//! then the bundle (`experiments/NAME.toml` likewise).

use std::path::{Component, Path, PathBuf};

/// The pseudo folder the bundled files live under; no file on disk is read below it.
pub const ROOT: &str = "<bundled>";

/// Every shipped file: its path in the repository and its text.
const FILES: &[(&str, &str)] = &[
    (
        "scenarios/effort-scaling.toml",
        include_str!("../../scenarios/effort-scaling.toml"),
    ),
    (
        "scenarios/effort4.toml",
        include_str!("../../scenarios/effort4.toml"),
    ),
    (
        "scenarios/warehouse16.toml",
        include_str!("../../scenarios/warehouse16.toml"),
    ),
    (
        "scenarios/warehouse16-zoned.toml",
        include_str!("../../scenarios/warehouse16-zoned.toml"),
    ),
    (
        "scenarios/warehouse2.toml",
        include_str!("../../scenarios/warehouse2.toml"),
    ),
    (
        "scenarios/warehouse32.toml",
        include_str!("../../scenarios/warehouse32.toml"),
    ),
    (
        "scenarios/warehouse32-zoned.toml",
        include_str!("../../scenarios/warehouse32-zoned.toml"),
    ),
    (
        "scenarios/warehouse32-mixed.toml",
        include_str!("../../scenarios/warehouse32-mixed.toml"),
    ),
    (
        "scenarios/warehouse4.toml",
        include_str!("../../scenarios/warehouse4.toml"),
    ),
    (
        "scenarios/warehouse64.toml",
        include_str!("../../scenarios/warehouse64.toml"),
    ),
    (
        "scenarios/warehouse128.toml",
        include_str!("../../scenarios/warehouse128.toml"),
    ),
    (
        "scenarios/warehouse256.toml",
        include_str!("../../scenarios/warehouse256.toml"),
    ),
    (
        "scenarios/warehouse512.toml",
        include_str!("../../scenarios/warehouse512.toml"),
    ),
    (
        "scenarios/warehouse1024.toml",
        include_str!("../../scenarios/warehouse1024.toml"),
    ),
    (
        "scenarios/warehouse8-battery.toml",
        include_str!("../../scenarios/warehouse8-battery.toml"),
    ),
    (
        "scenarios/warehouse8-lowload.toml",
        include_str!("../../scenarios/warehouse8-lowload.toml"),
    ),
    (
        "scenarios/warehouse8-mixed.toml",
        include_str!("../../scenarios/warehouse8-mixed.toml"),
    ),
    (
        "scenarios/warehouse8-rush.toml",
        include_str!("../../scenarios/warehouse8-rush.toml"),
    ),
    (
        "scenarios/warehouse8.toml",
        include_str!("../../scenarios/warehouse8.toml"),
    ),
    (
        "experiments/effort-scaling.toml",
        include_str!("../../experiments/effort-scaling.toml"),
    ),
    (
        "experiments/effort4.toml",
        include_str!("../../experiments/effort4.toml"),
    ),
    (
        "experiments/tuned-warehouse8-battery.toml",
        include_str!("../../experiments/tuned-warehouse8-battery.toml"),
    ),
    (
        "experiments/tuned-warehouse8-rush.toml",
        include_str!("../../experiments/tuned-warehouse8-rush.toml"),
    ),
    (
        "experiments/tuned-warehouse8-lowload.toml",
        include_str!("../../experiments/tuned-warehouse8-lowload.toml"),
    ),
    (
        "experiments/tuned-warehouse8-mixed.toml",
        include_str!("../../experiments/tuned-warehouse8-mixed.toml"),
    ),
    (
        "experiments/tuned-warehouse8.toml",
        include_str!("../../experiments/tuned-warehouse8.toml"),
    ),
    (
        "experiments/tuned-at32-warehouse32-mixed.toml",
        include_str!("../../experiments/tuned-at32-warehouse32-mixed.toml"),
    ),
    (
        "experiments/tuned-warehouse32-mixed.toml",
        include_str!("../../experiments/tuned-warehouse32-mixed.toml"),
    ),
    (
        "experiments/warehouse.toml",
        include_str!("../../experiments/warehouse.toml"),
    ),
    (
        "experiments/warehouse32.toml",
        include_str!("../../experiments/warehouse32.toml"),
    ),
    (
        "experiments/warehouse16-zoned.toml",
        include_str!("../../experiments/warehouse16-zoned.toml"),
    ),
    (
        "experiments/warehouse32-zoned.toml",
        include_str!("../../experiments/warehouse32-zoned.toml"),
    ),
    (
        "experiments/warehouse32-mixed.toml",
        include_str!("../../experiments/warehouse32-mixed.toml"),
    ),
    (
        "experiments/warehouse64.toml",
        include_str!("../../experiments/warehouse64.toml"),
    ),
    (
        "experiments/warehouse128.toml",
        include_str!("../../experiments/warehouse128.toml"),
    ),
    (
        "experiments/warehouse256.toml",
        include_str!("../../experiments/warehouse256.toml"),
    ),
    (
        "experiments/warehouse512.toml",
        include_str!("../../experiments/warehouse512.toml"),
    ),
    (
        "experiments/warehouse1024.toml",
        include_str!("../../experiments/warehouse1024.toml"),
    ),
    (
        "experiments/warehouse8-battery.toml",
        include_str!("../../experiments/warehouse8-battery.toml"),
    ),
    (
        "experiments/warehouse8-lowload.toml",
        include_str!("../../experiments/warehouse8-lowload.toml"),
    ),
    (
        "experiments/warehouse8-mixed.toml",
        include_str!("../../experiments/warehouse8-mixed.toml"),
    ),
    (
        "experiments/warehouse8-rush.toml",
        include_str!("../../experiments/warehouse8-rush.toml"),
    ),
    (
        "assets/layouts/warehouse16.txt",
        include_str!("../../assets/layouts/warehouse16.txt"),
    ),
    (
        "assets/layouts/warehouse2.txt",
        include_str!("../../assets/layouts/warehouse2.txt"),
    ),
    (
        "assets/layouts/warehouse32.txt",
        include_str!("../../assets/layouts/warehouse32.txt"),
    ),
    (
        "assets/layouts/warehouse16-zoned.txt",
        include_str!("../../assets/layouts/warehouse16-zoned.txt"),
    ),
    (
        "assets/layouts/warehouse32-zoned.txt",
        include_str!("../../assets/layouts/warehouse32-zoned.txt"),
    ),
    (
        "assets/layouts/warehouse4.txt",
        include_str!("../../assets/layouts/warehouse4.txt"),
    ),
    (
        "assets/layouts/warehouse64.txt",
        include_str!("../../assets/layouts/warehouse64.txt"),
    ),
    (
        "assets/layouts/warehouse128.txt",
        include_str!("../../assets/layouts/warehouse128.txt"),
    ),
    (
        "assets/layouts/warehouse256.txt",
        include_str!("../../assets/layouts/warehouse256.txt"),
    ),
    (
        "assets/layouts/warehouse512.txt",
        include_str!("../../assets/layouts/warehouse512.txt"),
    ),
    (
        "assets/layouts/warehouse1024.txt",
        include_str!("../../assets/layouts/warehouse1024.txt"),
    ),
    (
        "assets/layouts/warehouse8.txt",
        include_str!("../../assets/layouts/warehouse8.txt"),
    ),
];

/// The bundled path of a repository file, such as `<bundled>/scenarios/warehouse8.toml`.
pub fn path(repository_path: &str) -> PathBuf {
    Path::new(ROOT).join(repository_path)
}

/// The text of a bundled file, if `path` names one: `<bundled>/` then a repository path,
/// `.` and `..` taken lexically (`<bundled>/scenarios/../assets/layouts/warehouse8.txt`).
pub fn text(path: &Path) -> Option<&'static str> {
    let mut components = path.components();
    match components.next() {
        Some(Component::Normal(first)) if first == ROOT => {}
        _ => return None,
    }
    let mut parts: Vec<&str> = Vec::new();
    for c in components {
        match c {
            Component::Normal(p) => parts.push(p.to_str()?),
            Component::CurDir => {}
            // Above the bundle's root is outside it.
            Component::ParentDir => {
                parts.pop()?;
            }
            Component::RootDir | Component::Prefix(_) => return None,
        }
    }
    let wanted = parts.join("/");
    FILES
        .iter()
        .find(|(name, _)| *name == wanted)
        .map(|(_, text)| *text)
}

/// Whether `path` is a file on disk or in the bundle.
pub fn is_file(path: &Path) -> bool {
    text(path).is_some() || (!path.starts_with(ROOT) && path.is_file())
}

/// The repository paths of the bundled files.
pub fn names() -> impl Iterator<Item = &'static str> {
    FILES.iter().map(|(name, _)| *name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every file in the shipped folders is bundled, with the same text.
    #[test]
    fn every_shipped_file_is_bundled_as_it_is_on_disk() {
        let root = crate::checkout();
        let mut on_disk = Vec::new();
        for folder in ["scenarios", "experiments", "assets/layouts"] {
            for entry in std::fs::read_dir(root.join(folder)).unwrap() {
                let name = entry.unwrap().file_name().into_string().unwrap();
                on_disk.push(format!("{folder}/{name}"));
            }
        }
        on_disk.sort();
        let mut bundled: Vec<&str> = names().collect();
        bundled.sort();
        assert_eq!(
            on_disk, bundled,
            "the bundle lists every shipped file and no other"
        );
        for name in &on_disk {
            let disk = std::fs::read_to_string(root.join(name)).unwrap();
            assert_eq!(text(&path(name)), Some(disk.as_str()), "{name} differs");
        }
    }

    #[test]
    fn paths_resolve_lexically_inside_the_bundle_only() {
        let layout = Path::new("<bundled>/scenarios/../assets/layouts/warehouse8.txt");
        assert!(text(layout).is_some_and(|t| !t.is_empty()));
        assert!(text(Path::new("<bundled>/./scenarios/warehouse8.toml")).is_some());
        assert_eq!(
            text(Path::new("<bundled>/../scenarios/warehouse8.toml")),
            None
        );
        assert_eq!(text(Path::new("scenarios/warehouse8.toml")), None);
        assert_eq!(text(Path::new("<bundled>/scenarios/nope.toml")), None);
        assert!(!is_file(Path::new("<bundled>/scenarios")));
    }
}
