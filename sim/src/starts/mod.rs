//! Start states made from other policies' rollouts, above the tasks whose
//! rules they use: STI buffers of the other expert's states ([`sti`]) and
//! demonstrations recorded to imitate ([`imitation`]). The scripted scoop
//! and toss motions are the scoop_toss task's own
//! ([`crate::tasks::scripted`]); the states a world is given are plain data
//! ([`crate::physics::world::StartStates`]).

pub mod imitation;
pub mod sti;
