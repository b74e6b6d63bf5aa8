//! The order stream: Poisson arrivals at pick faces, a bounded queue of unclaimed orders, and
//! every order's life (created, claimed, picked, completed) with its times.

use super::{OrderId, RobotId, ZoneId};
use crate::scenario::Cell;
use serde::Serialize;
use std::collections::HashMap;

/// One customer order: a pick at a face, delivered to the pack station.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Order {
    /// The order's id, its index in the order book.
    pub id: OrderId,
    /// The pick face it is picked at.
    pub face: Cell,
    /// Simulated time it arrived, in seconds.
    pub created_s: f64,
    /// Simulated time a robot claimed it, in seconds (`None` while unclaimed).
    pub claimed_s: Option<f64>,
    /// Simulated time its pick finished, in seconds.
    pub picked_s: Option<f64>,
    /// Simulated time it was delivered, in seconds.
    pub completed_s: Option<f64>,
    /// The robot that holds the order, once claimed.
    pub robot: Option<RobotId>,
}

/// Where an order is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OrderStage {
    /// Waiting for a robot to claim it.
    Pending,
    /// Claimed by a robot and not yet delivered.
    InProgress,
    /// Delivered at a drop point.
    Completed,
}

impl Order {
    /// Where the order is in its life now.
    pub fn stage(&self) -> OrderStage {
        match (self.robot, self.completed_s) {
            (_, Some(_)) => OrderStage::Completed,
            (Some(_), None) => OrderStage::InProgress,
            (None, None) => OrderStage::Pending,
        }
    }
}

/// All orders of an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderBook {
    /// Every order of the episode, by id.
    orders: Vec<Order>,
    /// Ids of unclaimed orders, oldest first.
    pending: Vec<OrderId>,
    /// Each order's zone, by id.
    zone: Vec<ZoneId>,
    /// Each zone's unclaimed orders, oldest first (`pending` by zone).
    zone_pending: Vec<Vec<OrderId>>,
    /// Arrivals turned away because the pending queue was full.
    pub rejected: usize,
    /// Orders completed so far.
    pub completed: usize,
    /// Simulated time of the next arrival.
    pub next_arrival_s: f64,
    /// Orders not yet picked at each pick face that has any.
    open_at: HashMap<Cell, u32>,
}

/// Order counts by stage; `created == pending + in_progress + completed` always holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct OrderCounts {
    /// Orders arrived so far (rejected arrivals not included).
    pub created: usize,
    /// Orders waiting unclaimed.
    pub pending: usize,
    /// Orders claimed and not yet delivered.
    pub in_progress: usize,
    /// Orders delivered.
    pub completed: usize,
    /// Arrivals turned away because the pending queue was full.
    pub rejected: usize,
}

impl OrderBook {
    /// An empty order book for a floor of `zones` zones whose first arrival is at
    /// `first_arrival_s` seconds.
    pub fn new(first_arrival_s: f64, zones: usize) -> Self {
        Self {
            orders: Vec::new(),
            pending: Vec::new(),
            zone: Vec::new(),
            zone_pending: vec![Vec::new(); zones],
            rejected: 0,
            completed: 0,
            next_arrival_s: first_arrival_s,
            open_at: HashMap::new(),
        }
    }

    /// Adds an order at `face`, in zone `zone`, created at `now_s`; returns its id.
    pub fn create(&mut self, face: Cell, zone: ZoneId, now_s: f64) -> OrderId {
        let id = OrderId::new(self.orders.len());
        self.orders.push(Order {
            id,
            face,
            created_s: now_s,
            claimed_s: None,
            picked_s: None,
            completed_s: None,
            robot: None,
        });
        self.pending.push(id);
        self.zone.push(zone);
        self.zone_pending[zone.index()].push(id);
        *self.open_at.entry(face).or_insert(0) += 1;
        id
    }

    /// Gives pending order `id` to `robot`.
    pub fn claim(&mut self, id: OrderId, robot: RobotId, now_s: f64) {
        self.pending.retain(|&o| o != id);
        self.zone_pending[self.zone[id.index()].index()].retain(|&o| o != id);
        let order = &mut self.orders[id.index()];
        order.robot = Some(robot);
        order.claimed_s = Some(now_s);
    }

    /// Returns a claimed, not yet picked order to the queue (its robot was stranded).
    pub fn unclaim(&mut self, id: OrderId) {
        let order = &mut self.orders[id.index()];
        order.robot = None;
        order.claimed_s = None;
        for queue in [
            &mut self.pending,
            &mut self.zone_pending[self.zone[id.index()].index()],
        ] {
            queue.insert(queue.partition_point(|&o| o < id), id);
        }
    }

    /// Order `id` delivered at `now_s`.
    pub fn complete(&mut self, id: OrderId, now_s: f64) {
        self.orders[id.index()].completed_s = Some(now_s);
        self.completed += 1;
    }

    /// Whether a face already has an order that is not yet picked.
    pub fn face_has_open_order(&self, face: Cell) -> bool {
        self.open_at.get(&face).is_some_and(|&n| n > 0)
    }

    /// Order `id` picked at `now_s`: its face is open for a new order.
    pub(crate) fn pick(&mut self, id: OrderId, now_s: f64) {
        let order = &mut self.orders[id.index()];
        order.picked_s = Some(now_s);
        if let Some(n) = self.open_at.get_mut(&order.face) {
            *n -= 1;
            if *n == 0 {
                self.open_at.remove(&order.face);
            }
        }
    }

    /// Order `id`.
    pub fn get(&self, id: OrderId) -> &Order {
        &self.orders[id.index()]
    }

    /// Every order of the episode so far, by id.
    pub fn all(&self) -> &[Order] {
        &self.orders
    }

    /// The unclaimed orders' ids, oldest first.
    pub fn pending(&self) -> &[OrderId] {
        &self.pending
    }

    /// Zone `zone`'s unclaimed orders' ids, oldest first.
    pub fn pending_in(&self, zone: ZoneId) -> &[OrderId] {
        &self.zone_pending[zone.index()]
    }

    /// Whether an order waits in each zone, by zone.
    pub fn zones_waiting(&self) -> impl Iterator<Item = bool> + '_ {
        self.zone_pending.iter().map(|q| !q.is_empty())
    }

    /// The orders by stage, and the arrivals turned away.
    pub fn counts(&self) -> OrderCounts {
        let completed = self.completed;
        let pending = self.pending.len();
        OrderCounts {
            created: self.orders.len(),
            pending,
            in_progress: self.orders.len() - pending - completed,
            completed,
            rejected: self.rejected,
        }
    }
}
