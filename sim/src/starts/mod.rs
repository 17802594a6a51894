//! Where episodes start besides a standing robot: the scripted scoop and
//! toss motions and their states ([`scripted`]), STI buffers of the other
//! expert's states ([`sti`]), and demonstrations to imitate
//! ([`imitation`]).

pub mod imitation;
pub mod scripted;
pub mod sti;
