//! Which bodies of the cell can touch: collision groups, so that the broad phase does not even
//! pair the others. An arm never touches itself (adjacent links overlap by design) nor what it
//! carries rigidly (arm A its block, arm B its peg); everything else can meet: the peg and the
//! block, either arm and the other's load, the two arms.
//!
//! Without them the cell at rest had 418 contact pairs (291 of them arm A's links against its own
//! block's pieces, 25 within an arm), none with a solver contact; with them, 102.

use rapier3d::prelude::{Group, InteractionGroups, InteractionTestMode};

/// What a collider belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// A link of arm A (the object's arm), flange included.
    ArmA,
    /// A link of arm B (the tool's arm).
    ArmB,
    /// A piece of the hole block (carried by arm A).
    Block,
    /// The peg (carried by arm B).
    Peg,
}

impl Role {
    fn bit(self) -> Group {
        match self {
            Role::ArmA => Group::GROUP_1,
            Role::ArmB => Group::GROUP_2,
            Role::Block => Group::GROUP_3,
            Role::Peg => Group::GROUP_4,
        }
    }

    /// The roles this one can touch.
    fn touches(self) -> Group {
        match self {
            Role::ArmA => Role::ArmB.bit() | Role::Peg.bit(),
            Role::ArmB => Role::ArmA.bit() | Role::Block.bit(),
            Role::Block => Role::Peg.bit() | Role::ArmB.bit(),
            Role::Peg => Role::Block.bit() | Role::ArmA.bit(),
        }
    }

    /// The collision groups of a collider of this role.
    pub fn groups(self) -> InteractionGroups {
        InteractionGroups::new(self.bit(), self.touches(), InteractionTestMode::And)
    }
}
