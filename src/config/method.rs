//! The methods an experiment compares, named as in the paper's figures: the one type that the
//! config (`experiment.methods`), the protocol and the RL stage (`mtlrp rl --baseline`) share.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

use mtlrp_model::limits::MAX_STATE_DIM;
use mtlrp_model::TaskCoherence;

/// A representation-learning strategy (or a reference policy).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Method {
    /// MT-LRP with a task-coherence variant (`mtlrp` is `mtlrp-both`).
    Mtlrp(TaskCoherence),
    /// LRP with M state dimensions (`lrp-4`, `lrp-2`).
    Lrp(usize),
    /// PCA with M components (`pca-20`).
    Pca(usize),
    Raw,
    TruePosition,
    Random,
    Oracle,
}

impl Method {
    /// Whether this method learns policies (random and oracle do not).
    pub fn learns(&self) -> bool {
        !matches!(self, Method::Random | Method::Oracle)
    }

    /// Whether its representation is trained with the robotic priors.
    pub fn trains_encoder(&self) -> bool {
        matches!(self, Method::Mtlrp(_) | Method::Lrp(_))
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            Method::Mtlrp(TaskCoherence::Both) => write!(f, "mtlrp"),
            Method::Mtlrp(TaskCoherence::None) => write!(f, "mtlrp-none"),
            Method::Mtlrp(TaskCoherence::Consistency) => write!(f, "mtlrp-consistency"),
            Method::Mtlrp(TaskCoherence::Separation) => write!(f, "mtlrp-separation"),
            Method::Lrp(m) => write!(f, "lrp-{m}"),
            Method::Pca(m) => write!(f, "pca-{m}"),
            Method::Raw => write!(f, "raw"),
            Method::TruePosition => write!(f, "true-position"),
            Method::Random => write!(f, "random"),
            Method::Oracle => write!(f, "oracle"),
        }
    }
}

pub const METHOD_NAMES: &str =
    "mtlrp, mtlrp-none, mtlrp-consistency, mtlrp-separation, mtlrp-both, lrp-M, pca-M, raw, true-position, random, oracle";

impl FromStr for Method {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let spec = match s {
            "mtlrp" | "mtlrp-both" => Method::Mtlrp(TaskCoherence::Both),
            "mtlrp-none" => Method::Mtlrp(TaskCoherence::None),
            "mtlrp-consistency" => Method::Mtlrp(TaskCoherence::Consistency),
            "mtlrp-separation" => Method::Mtlrp(TaskCoherence::Separation),
            "raw" => Method::Raw,
            "true-position" => Method::TruePosition,
            "random" => Method::Random,
            "oracle" => Method::Oracle,
            // LRP's state is an encoder's (within the model's limits); PCA's at most the 16×16×3 pixels.
            _ => match s.split_once('-') {
                Some(("lrp", m)) if is_count(m) => Method::Lrp(state_dims(s, m, MAX_STATE_DIM)?),
                Some(("pca", m)) if is_count(m) => Method::Pca(state_dims(s, m, 768)?),
                _ => return Err(format!("unknown method {s:?}; expected one of {METHOD_NAMES}")),
            },
        };
        Ok(spec)
    }
}

fn is_count(m: &str) -> bool {
    !m.is_empty() && m.bytes().all(|b| b.is_ascii_digit())
}

/// The M of method `name` ("lrp-M", "pca-M"): 1..=`most`.
fn state_dims(name: &str, m: &str, most: usize) -> Result<usize, String> {
    m.parse::<usize>()
        .ok()
        .filter(|m| (1..=most).contains(m))
        .ok_or_else(|| format!("method {name:?}: M must be 1..={most} state dimensions, found {m}"))
}

impl TryFrom<String> for Method {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl From<Method> for String {
    fn from(m: Method) -> String {
        m.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for name in [
            "mtlrp",
            "mtlrp-none",
            "mtlrp-consistency",
            "mtlrp-separation",
            "lrp-4",
            "lrp-2",
            "pca-20",
            "raw",
            "true-position",
            "random",
            "oracle",
        ] {
            let m: Method = name.parse().unwrap();
            assert_eq!(m.to_string(), name);
        }
        assert!("lrp-0".parse::<Method>().unwrap_err().contains("M must be 1..="));
        assert!("pca-769".parse::<Method>().unwrap_err().contains("M must be 1..=768 state dimensions, found 769"));
        assert!("lrp-x".parse::<Method>().unwrap_err().contains("unknown method"));
        assert!("cnn".parse::<Method>().unwrap_err().contains("expected one of"));
    }
}
