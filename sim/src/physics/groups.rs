//! Which bodies of the cell can touch: collision groups, so that the broad phase does not even
//! pair the others. An arm never touches itself (adjacent links overlap by design) nor what it
//! carries rigidly (arm A its block, arm B its peg); everything else can meet: the peg and the
//! block, either arm and the other's load, the two arms. The fixed links of the arms' URDFs
//! (a torso, a head) touch everything but themselves and the arms' first moving links, which sit
//! against them by design as adjacent links do.
//!
//! Without them the cell at rest had 418 contact pairs (291 of them arm A's links against its own
//! block's pieces, 25 within an arm), none with a solver contact; with them, 102.

use rapier3d::prelude::{Group, InteractionGroups, InteractionTestMode};

/// What a collider belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// A link of arm A (the object's arm), flange included.
    ArmA,
    /// Arm A's base link, its first moving link and what is rigid with them.
    ArmAProximal,
    /// A link of arm B (the tool's arm).
    ArmB,
    /// Arm B's base link, its first moving link and what is rigid with them.
    ArmBProximal,
    /// A link of an arm's URDF outside both arms (a torso, a head), fixed.
    Fixture,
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
            Role::ArmAProximal => Group::GROUP_5,
            Role::ArmBProximal => Group::GROUP_6,
            Role::Fixture => Group::GROUP_7,
        }
    }

    /// The proximal role of an arm's role.
    pub fn proximal(self) -> Role {
        match self {
            Role::ArmA => Role::ArmAProximal,
            Role::ArmB => Role::ArmBProximal,
            other => other,
        }
    }

    /// The roles this one can touch.
    fn touches(self) -> Group {
        let (a, b) = (
            Role::ArmA.bit() | Role::ArmAProximal.bit(),
            Role::ArmB.bit() | Role::ArmBProximal.bit(),
        );
        let f = Role::Fixture.bit();
        match self {
            Role::ArmA => b | Role::Peg.bit() | f,
            Role::ArmAProximal => b | Role::Peg.bit(),
            Role::ArmB => a | Role::Block.bit() | f,
            Role::ArmBProximal => a | Role::Block.bit(),
            Role::Block => Role::Peg.bit() | b | f,
            Role::Peg => Role::Block.bit() | a | f,
            Role::Fixture => {
                Role::ArmA.bit() | Role::ArmB.bit() | Role::Block.bit() | Role::Peg.bit()
            }
        }
    }

    /// The collision groups of a collider of this role.
    pub fn groups(self) -> InteractionGroups {
        InteractionGroups::new(self.bit(), self.touches(), InteractionTestMode::And)
    }
}
