//! The two experts of the hierarchy (approach and scoop_toss), their
//! indices in the meta-policy's output and in `JointCmdMsg::expert`.

/// One of the two experts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Expert {
    /// pi_approach.
    Approach = 0,
    /// pi_scoop_toss.
    ScoopToss = 1,
}

impl Expert {
    /// The expert for a meta-policy output index.
    pub fn from_index(i: u8) -> Option<Self> {
        match i {
            0 => Some(Expert::Approach),
            1 => Some(Expert::ScoopToss),
            _ => None,
        }
    }

    /// The meta-policy's choice from its two outputs: the larger one (the
    /// expert of highest probability). NaN picks approach;
    /// `PolicyOutput::is_finite` still reports the fault.
    pub fn choose(logits: &[f32; 2]) -> Self {
        if logits[1] > logits[0] { Expert::ScoopToss } else { Expert::Approach }
    }

    /// Name in the paper's words.
    pub fn name(self) -> &'static str {
        match self {
            Expert::Approach => "approach",
            Expert::ScoopToss => "scoop_toss",
        }
    }
}
