//! The floor's zones as the world uses them: each cell's zone, each robot's home zone, and
//! each zone's pick faces, drop points and pads in the layout's order (so with one zone every
//! search visits them exactly as the whole layout lists them).

use super::{DropId, PadId, RobotId, ZoneId};
use crate::scenario::{Cell, Scenario, ZoneGrid};

/// The zones of a scenario's floor ([`ZoneGrid`]), with what each one holds.
#[derive(Debug, Clone)]
pub struct Zones {
    grid: ZoneGrid,
    width: usize,
    height: usize,
    /// Each robot's home zone: the zone of its start cell.
    home: Vec<ZoneId>,
    /// Each zone's robots, in id order.
    robots: Vec<Vec<RobotId>>,
    /// Each zone's pick faces, as indices into the layout's list.
    faces: Vec<Vec<usize>>,
    /// Each pick face's place in its zone's list.
    face_slot: Vec<usize>,
    drops: Vec<Vec<DropId>>,
    pads: Vec<Vec<PadId>>,
}

impl Zones {
    /// The zones of `scenario` (checked: every zone has a face, a drop point, a pad and a
    /// robot).
    pub fn new(scenario: &Scenario) -> Zones {
        let layout = &scenario.layout;
        let grid = scenario.config.zones;
        let (width, height) = (layout.width, layout.height);
        let zone = |c: Cell| ZoneId::new(grid.zone_of(c.col, c.row, width, height));
        let mut faces = vec![Vec::new(); grid.count()];
        let mut face_slot = Vec::with_capacity(layout.pick_faces.len());
        for (k, &c) in layout.pick_faces.iter().enumerate() {
            let list = &mut faces[zone(c).index()];
            face_slot.push(list.len());
            list.push(k);
        }
        let mut drops = vec![Vec::new(); grid.count()];
        for d in DropId::all(layout.drop_points.len()) {
            drops[zone(layout.drop_points[d.index()]).index()].push(d);
        }
        let mut pads = vec![Vec::new(); grid.count()];
        for p in PadId::all(layout.charging_pads.len()) {
            let c = layout.charging_pads[p.index()];
            pads[zone(c).index()].push(p);
        }
        let home: Vec<ZoneId> = layout.robot_starts[..scenario.config.robots.count]
            .iter()
            .map(|&c| zone(c))
            .collect();
        let mut robots = vec![Vec::new(); grid.count()];
        for id in RobotId::all(home.len()) {
            robots[home[id.index()].index()].push(id);
        }
        Zones {
            grid,
            width,
            height,
            home,
            robots,
            faces,
            face_slot,
            drops,
            pads,
        }
    }

    /// How many zones.
    pub fn count(&self) -> usize {
        self.grid.count()
    }

    /// The zone of `cell`.
    pub fn of(&self, cell: Cell) -> ZoneId {
        ZoneId::new(
            self.grid
                .zone_of(cell.col, cell.row, self.width, self.height),
        )
    }

    /// Robot `id`'s home zone, where it takes orders, drops and charges.
    pub fn home(&self, id: RobotId) -> ZoneId {
        self.home[id.index()]
    }

    /// Zone `z`'s robots, in id order.
    pub fn robots(&self, z: ZoneId) -> &[RobotId] {
        &self.robots[z.index()]
    }

    /// Zone `z`'s pick faces, as indices into the layout's list, in its order.
    pub fn faces(&self, z: ZoneId) -> &[usize] {
        &self.faces[z.index()]
    }

    /// Pick face `face`'s (an index into the layout's list) place in its zone's list.
    pub fn face_slot(&self, face: usize) -> usize {
        self.face_slot[face]
    }

    /// Zone `z`'s drop points, in the layout's order.
    pub fn drops(&self, z: ZoneId) -> &[DropId] {
        &self.drops[z.index()]
    }

    /// Zone `z`'s charging pads, in the layout's order.
    pub fn pads(&self, z: ZoneId) -> &[PadId] {
        &self.pads[z.index()]
    }

    /// Zone `z`'s shape, as a zone-local learner sees it: its robots and its charging pads.
    pub fn shape(&self, z: ZoneId) -> (usize, usize) {
        (self.robots(z).len(), self.pads(z).len())
    }

    /// The first zone whose shape differs from zone 0's, if any (`None`: zones of one shape).
    pub fn unlike_first(&self) -> Option<ZoneId> {
        let first = self.shape(ZoneId::new(0));
        ZoneId::all(self.count()).find(|&z| self.shape(z) != first)
    }
}
