//! The warehouse floor as an ASCII map: one character per 1 m x 1 m cell.
//!
//! Grid frame: `Cell { col, row }`, row 0 is the first map line. World frame (metres): x east
//! along columns, y down along rows, so cell `(col, row)` covers `[col, col+1] x [row, row+1]`
//! and the map reads the same in a viewer as in the file. Lines starting with `;` are comments.

use super::ZoneGrid;
use serde::Serialize;

/// Most path lengths navigation may keep: one per goal cell (pick face, drop point, charging
/// pad) and walkable cell, 4 bytes each, so at most 1 GiB.
pub const MAX_PATH_TABLE_ENTRIES: usize = 1 << 28;

/// What one cell of the map is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum CellKind {
    /// `#`: solid wall.
    Wall,
    /// `.`: open floor.
    Floor,
    /// `R`: solid shelving rack.
    Rack,
    /// `P`: floor beside a rack where a robot stands to pick.
    PickFace,
    /// `=`: the pack station's solid counter.
    PackStation,
    /// `D`: floor where a robot drops an order at the pack station.
    DropPoint,
    /// `C`: floor with a charging pad.
    ChargingPad,
    /// `S`: floor where a robot starts an episode.
    RobotStart,
}

impl CellKind {
    /// The map character for each kind, the legend of every layout file.
    pub const LEGEND: [(char, CellKind); 8] = [
        ('#', CellKind::Wall),
        ('.', CellKind::Floor),
        ('R', CellKind::Rack),
        ('P', CellKind::PickFace),
        ('=', CellKind::PackStation),
        ('D', CellKind::DropPoint),
        ('C', CellKind::ChargingPad),
        ('S', CellKind::RobotStart),
    ];

    fn from_char(c: char) -> Option<CellKind> {
        Self::LEGEND
            .iter()
            .find(|(ch, _)| *ch == c)
            .map(|(_, k)| *k)
    }

    /// Whether a robot can stand on this cell.
    pub fn is_walkable(self) -> bool {
        !matches!(
            self,
            CellKind::Wall | CellKind::Rack | CellKind::PackStation
        )
    }
}

/// A rectangle of solid cells: `width` x `height` cells from `first` (its lowest column
/// and row).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SolidRect {
    pub first: Cell,
    pub width: usize,
    pub height: usize,
}

/// A cell of the grid by column and row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct Cell {
    /// Column, 0 the leftmost.
    pub col: usize,
    /// Row, 0 the first map line.
    pub row: usize,
}

impl Cell {
    /// World coordinates (metres) of the cell's centre.
    pub fn center(self) -> (f32, f32) {
        (self.col as f32 + 0.5, self.row as f32 + 0.5)
    }
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "(col {}, row {})", self.col, self.row)
    }
}

/// A layout problem, located by 1-based line and column of the file (0 = not one place).
#[derive(Debug, Clone, PartialEq)]
pub struct LayoutProblem {
    /// 1-based line of the file (0 when the problem is the map as a whole).
    pub line: usize,
    /// 1-based column of the file (0 when the problem is a whole line or the map).
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

/// A parsed map: its cells and the special cells listed in reading order.
#[derive(Debug, Clone, Serialize)]
pub struct Layout {
    /// Width of the map in cells (a cell is 1 m square).
    pub width: usize,
    /// Height of the map in cells (map lines).
    pub height: usize,
    cells: Vec<CellKind>,
    /// The pick faces, where orders are picked.
    pub pick_faces: Vec<Cell>,
    /// The drop points, where orders are delivered.
    pub drop_points: Vec<Cell>,
    /// The charging pads.
    pub charging_pads: Vec<Cell>,
    /// The cells where robots start an episode.
    pub robot_starts: Vec<Cell>,
    /// File line (1-based) of each map row, for error messages.
    #[serde(skip)]
    row_lines: Vec<usize>,
}

impl Layout {
    /// Parses map text. Checks that the map is rectangular and uses only legend characters;
    /// [`Layout::check_usable`] checks that a fleet can work in it.
    pub fn parse(text: &str) -> Result<Layout, LayoutProblem> {
        let mut cells = Vec::new();
        let mut row_lines = Vec::new();
        let mut width = None;
        for (line_idx, line) in text.lines().enumerate() {
            let line = line.trim_end();
            if line.is_empty() || line.starts_with(';') {
                continue;
            }
            let line_no = line_idx + 1;
            let mut n = 0;
            for (col, ch) in line.chars().enumerate() {
                let kind = CellKind::from_char(ch).ok_or_else(|| LayoutProblem {
                    line: line_no,
                    column: col + 1,
                    message: format!(
                        "unknown map character '{ch}' (legend: {})",
                        CellKind::LEGEND
                            .iter()
                            .map(|(c, k)| format!("'{c}' {k:?}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                })?;
                cells.push(kind);
                n += 1;
            }
            match width {
                None => width = Some(n),
                Some(w) if w != n => {
                    return Err(LayoutProblem {
                        line: line_no,
                        column: 0,
                        message: format!(
                            "map row has {n} cells but the first row has {w}: the map must be a rectangle"
                        ),
                    });
                }
                _ => {}
            }
            row_lines.push(line_no);
        }
        let width = width.ok_or_else(|| LayoutProblem {
            line: 0,
            column: 0,
            message: "the layout has no map rows".into(),
        })?;
        let height = row_lines.len();
        let mut layout = Layout {
            width,
            height,
            cells,
            pick_faces: Vec::new(),
            drop_points: Vec::new(),
            charging_pads: Vec::new(),
            robot_starts: Vec::new(),
            row_lines,
        };
        for row in 0..height {
            for col in 0..width {
                let cell = Cell { col, row };
                match layout.kind(cell) {
                    CellKind::PickFace => layout.pick_faces.push(cell),
                    CellKind::DropPoint => layout.drop_points.push(cell),
                    CellKind::ChargingPad => layout.charging_pads.push(cell),
                    CellKind::RobotStart => layout.robot_starts.push(cell),
                    _ => {}
                }
            }
        }
        Ok(layout)
    }

    /// The kind of a cell inside the map.
    pub fn kind(&self, cell: Cell) -> CellKind {
        self.cells[cell.row * self.width + cell.col]
    }

    /// Whether a robot can stand on the cell; cells outside the map are solid.
    pub fn is_walkable(&self, col: isize, row: isize) -> bool {
        col >= 0
            && row >= 0
            && (col as usize) < self.width
            && (row as usize) < self.height
            && self
                .kind(Cell {
                    col: col as usize,
                    row: row as usize,
                })
                .is_walkable()
    }

    /// The cell containing a world point, if it is inside the map.
    pub fn cell_at(&self, x: f32, y: f32) -> Option<Cell> {
        if x < 0.0 || y < 0.0 {
            return None;
        }
        let (col, row) = (x as usize, y as usize);
        (col < self.width && row < self.height).then_some(Cell { col, row })
    }

    /// Horizontal runs of solid cells as `(first cell, length)`.
    pub fn solid_runs(&self) -> Vec<(Cell, usize)> {
        let mut runs = Vec::new();
        for row in 0..self.height {
            let mut col = 0;
            while col < self.width {
                if self.kind(Cell { col, row }).is_walkable() {
                    col += 1;
                    continue;
                }
                let start = col;
                while col < self.width && !self.kind(Cell { col, row }).is_walkable() {
                    col += 1;
                }
                runs.push((Cell { col: start, row }, col - start));
            }
        }
        runs
    }

    /// Solid cells covered by rectangles, one static collider each: each horizontal run
    /// stacked with the identical runs (same first column and length) in the rows below it.
    /// Few colliders keep rapier's broad phase small; the covered cells are exactly the
    /// solid ones.
    pub fn solid_rects(&self) -> Vec<SolidRect> {
        let mut rects: Vec<SolidRect> = Vec::new();
        // Index into `rects` of the rectangle that ends in the previous row, by (col, width).
        let mut open: std::collections::HashMap<(usize, usize), usize> = Default::default();
        let mut row_open = std::collections::HashMap::new();
        let mut last_row = None;
        for (first, width) in self.solid_runs() {
            if last_row != Some(first.row) {
                open = std::mem::take(&mut row_open);
                last_row = Some(first.row);
            }
            let key = (first.col, width);
            let index = match open.get(&key) {
                Some(&i) if rects[i].first.row + rects[i].height == first.row => {
                    rects[i].height += 1;
                    i
                }
                _ => {
                    rects.push(SolidRect {
                        first,
                        width,
                        height: 1,
                    });
                    rects.len() - 1
                }
            };
            row_open.insert(key, index);
        }
        rects
    }

    /// How many path lengths the navigation keeps: for each goal cell (pick face, drop point,
    /// pad), the walkable cells of its zone's window ([`ZoneGrid::window`]).
    pub fn path_table_entries(&self, zones: &ZoneGrid) -> usize {
        let zone = |c: &Cell| zones.zone_of(c.col, c.row, self.width, self.height);
        let mut goals = vec![0usize; zones.count()];
        for c in self
            .pick_faces
            .iter()
            .chain(&self.drop_points)
            .chain(&self.charging_pads)
        {
            goals[zone(c)] += 1;
        }
        (0..zones.count())
            .map(|z| {
                let (c0, r0, c1, r1) = zones.window(z, self.width, self.height);
                let walkable = (r0..r1)
                    .flat_map(|r| (c0..c1).map(move |c| (c, r)))
                    .filter(|&(c, r)| self.cells[r * self.width + c].is_walkable())
                    .count();
                goals[z].saturating_mul(walkable)
            })
            .fold(0usize, usize::saturating_add)
    }

    /// Locates a cell in the file for error messages.
    pub fn problem_at(&self, cell: Cell, message: String) -> LayoutProblem {
        LayoutProblem {
            line: self.row_lines.get(cell.row).copied().unwrap_or(0),
            column: cell.col + 1,
            message,
        }
    }

    /// Checks that a fleet of `robots` can work here: pads, drop points, pick faces and enough
    /// start cells exist; every robot (the first `robots` starts) can reach a pad, a pick face
    /// and a drop point from its start; and every pick face can be reached by some robot and
    /// reaches a drop point.
    pub fn check_usable(&self, robots: usize, zones: &ZoneGrid) -> Result<(), LayoutProblem> {
        let whole = |message: String| LayoutProblem {
            line: 0,
            column: 0,
            message,
        };
        if self.charging_pads.is_empty() {
            return Err(whole("the layout has no charging pad ('C')".into()));
        }
        if self.drop_points.is_empty() {
            return Err(whole(
                "the layout has no pack-station drop point ('D')".into(),
            ));
        }
        if self.pick_faces.is_empty() {
            return Err(whole("the layout has no pick face ('P')".into()));
        }
        if self.robot_starts.len() < robots {
            return Err(whole(format!(
                "the scenario has {robots} robots but the layout has only {} start cells ('S')",
                self.robot_starts.len()
            )));
        }
        let entries = self.path_table_entries(zones);
        if entries > MAX_PATH_TABLE_ENTRIES {
            return Err(whole(format!(
                "the layout's path table (a length from every goal cell, pick faces, drop points and pads, to every walkable cell of its zone's window) would hold {entries} lengths (4 bytes each), more than the {MAX_PATH_TABLE_ENTRIES} supported; [zones] keeps the lengths within each zone"
            )));
        }
        // Every robot must be able to work from where it starts: reach a pad, a pick face
        // and a drop point. Every pick face that gets orders must be served: some robot must
        // reach it, and a drop point must be reachable from it.
        let starts = &self.robot_starts[..robots];
        for (id, start) in starts.iter().enumerate() {
            let region = self.flood_fill(std::slice::from_ref(start));
            let lacks = [
                ("a charging pad", &self.charging_pads),
                ("a pick face", &self.pick_faces),
                ("a drop point", &self.drop_points),
            ]
            .into_iter()
            .find(|(_, cells)| !cells.iter().any(|c| region[c.row * self.width + c.col]));
            if let Some((what, _)) = lacks {
                return Err(self.problem_at(
                    *start,
                    format!("robot {id} starts at {start}, from where {what} is unreachable"),
                ));
            }
        }
        let served = self.flood_fill(starts);
        let drained = self.flood_fill(&self.drop_points);
        for face in &self.pick_faces {
            let k = face.row * self.width + face.col;
            let message = match (served[k], drained[k]) {
                (false, _) => {
                    format!("the pick face at {face} is unreachable: no robot's start reaches it")
                }
                (true, false) => format!("the pick face at {face} reaches no drop point"),
                (true, true) => continue,
            };
            return Err(self.problem_at(*face, message));
        }
        Ok(())
    }

    /// Walkable cells 4-connected to any of `from`.
    fn flood_fill(&self, from: &[Cell]) -> Vec<bool> {
        let mut seen = vec![false; self.width * self.height];
        let mut stack: Vec<Cell> = from.to_vec();
        for c in from {
            seen[c.row * self.width + c.col] = true;
        }
        while let Some(c) = stack.pop() {
            let (col, row) = (c.col as isize, c.row as isize);
            for (dc, dr) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                let (nc, nr) = (col + dc, row + dr);
                if self.is_walkable(nc, nr) {
                    let idx = nr as usize * self.width + nc as usize;
                    if !seen[idx] {
                        seen[idx] = true;
                        stack.push(Cell {
                            col: nc as usize,
                            row: nr as usize,
                        });
                    }
                }
            }
        }
        seen
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_cells_and_special_lists() {
        let l = Layout::parse("; legend\n#####\n#CPR#\n#SD.#\n#####\n").unwrap();
        assert_eq!((l.width, l.height), (5, 4));
        assert_eq!(l.charging_pads, vec![Cell { col: 1, row: 1 }]);
        assert_eq!(l.pick_faces, vec![Cell { col: 2, row: 1 }]);
        assert_eq!(l.drop_points, vec![Cell { col: 2, row: 2 }]);
        assert!(!l.is_walkable(3, 1));
        assert!(!l.is_walkable(-1, 0));
        assert!(l.check_usable(1, &ZoneGrid::default()).is_ok());
        assert!(l.check_usable(2, &ZoneGrid::default()).is_err());
    }

    #[test]
    fn ragged_rows_and_unknown_characters_name_their_line() {
        let e = Layout::parse("###\n#.\n").unwrap_err();
        assert_eq!(e.line, 2);
        let e = Layout::parse("###\n#x#\n").unwrap_err();
        assert_eq!((e.line, e.column), (2, 2));
    }

    /// Each solid cell is covered by exactly one rectangle, and nothing else is.
    fn assert_exact_cover(l: &Layout) -> usize {
        let rects = l.solid_rects();
        let mut covered = vec![0; l.width * l.height];
        for r in &rects {
            for row in r.first.row..r.first.row + r.height {
                for col in r.first.col..r.first.col + r.width {
                    covered[row * l.width + col] += 1;
                }
            }
        }
        for row in 0..l.height {
            for col in 0..l.width {
                let solid = !l.kind(Cell { col, row }).is_walkable();
                assert_eq!(
                    covered[row * l.width + col],
                    solid as i32,
                    "cell {col},{row}"
                );
            }
        }
        rects.len()
    }

    #[test]
    fn solid_rects_cover_exactly_the_solid_cells() {
        let l = Layout::parse("######\n#.RR.#\n#.RR.=\n#....=\n######\n").unwrap();
        // top, bottom, left wall, right wall (`#` and `=` alike), the 2x2 rack block.
        assert_eq!(assert_exact_cover(&l), 5);
        // A row without solid cells splits the columns above and below it.
        let l = Layout::parse("#.#\n...\n#.#\n").unwrap();
        assert_eq!(assert_exact_cover(&l), 4);
        // A run that ends and starts again in the same columns is two rectangles.
        let l = Layout::parse("RR\n..\nRR\nRR\n").unwrap();
        assert_eq!(assert_exact_cover(&l), 2);
    }

    #[test]
    fn solid_rects_cover_every_shipped_layout() {
        let dir = crate::checkout().join("assets/layouts");
        let mut checked = 0;
        for entry in std::fs::read_dir(dir).unwrap() {
            let text = std::fs::read_to_string(entry.unwrap().path()).unwrap();
            assert_exact_cover(&Layout::parse(&text).unwrap());
            checked += 1;
        }
        assert!(checked >= 5, "the shipped layouts were found");
    }

    #[test]
    fn solid_runs_merge_rows() {
        let l = Layout::parse("####\n#..#\n").unwrap();
        let runs = l.solid_runs();
        assert_eq!(runs[0], (Cell { col: 0, row: 0 }, 4));
        assert_eq!(runs.len(), 3);
    }
}
