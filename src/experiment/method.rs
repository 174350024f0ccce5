//! The methods an experiment compares, named as in the paper's figures.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

use mtlrp_model::TaskCoherence;

/// A representation-learning strategy (or a reference policy).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum MethodSpec {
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

impl MethodSpec {
    /// Whether this method learns policies (random and oracle do not).
    pub fn learns(&self) -> bool {
        !matches!(self, MethodSpec::Random | MethodSpec::Oracle)
    }

    /// Whether its representation is trained with the robotic priors.
    pub fn trains_encoder(&self) -> bool {
        matches!(self, MethodSpec::Mtlrp(_) | MethodSpec::Lrp(_))
    }
}

impl fmt::Display for MethodSpec {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            MethodSpec::Mtlrp(TaskCoherence::Both) => write!(f, "mtlrp"),
            MethodSpec::Mtlrp(TaskCoherence::None) => write!(f, "mtlrp-none"),
            MethodSpec::Mtlrp(TaskCoherence::Consistency) => write!(f, "mtlrp-consistency"),
            MethodSpec::Mtlrp(TaskCoherence::Separation) => write!(f, "mtlrp-separation"),
            MethodSpec::Lrp(m) => write!(f, "lrp-{m}"),
            MethodSpec::Pca(m) => write!(f, "pca-{m}"),
            MethodSpec::Raw => write!(f, "raw"),
            MethodSpec::TruePosition => write!(f, "true-position"),
            MethodSpec::Random => write!(f, "random"),
            MethodSpec::Oracle => write!(f, "oracle"),
        }
    }
}

pub const METHOD_NAMES: &str =
    "mtlrp, mtlrp-none, mtlrp-consistency, mtlrp-separation, mtlrp-both, lrp-M, pca-M, raw, true-position, random, oracle";

impl FromStr for MethodSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let dims = |rest: &str| rest.parse::<usize>().ok().filter(|m| (1..=768).contains(m));
        let spec = match s {
            "mtlrp" | "mtlrp-both" => MethodSpec::Mtlrp(TaskCoherence::Both),
            "mtlrp-none" => MethodSpec::Mtlrp(TaskCoherence::None),
            "mtlrp-consistency" => MethodSpec::Mtlrp(TaskCoherence::Consistency),
            "mtlrp-separation" => MethodSpec::Mtlrp(TaskCoherence::Separation),
            "raw" => MethodSpec::Raw,
            "true-position" => MethodSpec::TruePosition,
            "random" => MethodSpec::Random,
            "oracle" => MethodSpec::Oracle,
            _ => match s.split_once('-') {
                Some(("lrp", m)) if dims(m).is_some() => MethodSpec::Lrp(dims(m).unwrap()),
                Some(("pca", m)) if dims(m).is_some() => MethodSpec::Pca(dims(m).unwrap()),
                _ => return Err(format!("unknown method {s:?}; expected one of {METHOD_NAMES}")),
            },
        };
        Ok(spec)
    }
}

impl TryFrom<String> for MethodSpec {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl From<MethodSpec> for String {
    fn from(m: MethodSpec) -> String {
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
            let m: MethodSpec = name.parse().unwrap();
            assert_eq!(m.to_string(), name);
        }
        assert!("lrp-0".parse::<MethodSpec>().is_err());
        assert!("cnn".parse::<MethodSpec>().unwrap_err().contains("expected one of"));
    }
}
