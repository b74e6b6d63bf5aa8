//! Typed ids: a robot, an order, a charging pad and a drop point are each numbered from 0,
//! and each number has its own type, so the compiler checks every claim table and every task
//! (an order id where a robot id belongs does not compile). Serialised as the bare number.

use serde::{Deserialize, Serialize};

macro_rules! id {
    ($(#[$doc:meta])* $name:ident, $prefix:literal) => {
        $(#[$doc])*
        #[derive(
            Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
        )]
        #[serde(transparent)]
        pub struct $name(usize);

        impl $name {
            /// The id numbered `index`.
            pub const fn new(index: usize) -> Self {
                Self(index)
            }

            /// Its number: the index of what it names in its table.
            pub const fn index(self) -> usize {
                self.0
            }

            /// Every id below `count`, in order.
            pub fn all(count: usize) -> impl Iterator<Item = Self> {
                (0..count).map(Self)
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "{}{}", $prefix, self.0)
            }
        }
    };
}

id!(
    /// A robot: its index in the fleet, and the agent index of the environment.
    RobotId,
    "robot "
);
id!(
    /// An order: its index in the episode's order book, in order of arrival.
    OrderId,
    "order "
);
id!(
    /// A charging pad: its index in the layout's list of pads.
    PadId,
    "pad "
);
id!(
    /// A drop point of the pack station: its index in the layout's list of drop points.
    DropId,
    "drop point "
);
id!(
    /// A zone of the floor (`[zones]`): numbered row by row.
    ZoneId,
    "zone "
);

/// A table of the world indexed by a typed id (`robots[id]`, `pad_claims[pad]`).
macro_rules! index_by {
    ($id:ty, $item:ty) => {
        impl std::ops::Index<$id> for Vec<$item> {
            type Output = $item;
            fn index(&self, id: $id) -> &$item {
                &self[id.index()]
            }
        }

        impl std::ops::IndexMut<$id> for Vec<$item> {
            fn index_mut(&mut self, id: $id) -> &mut $item {
                &mut self[id.index()]
            }
        }
    };
}

index_by!(RobotId, super::Robot);
index_by!(PadId, Option<RobotId>);
index_by!(DropId, u32);
