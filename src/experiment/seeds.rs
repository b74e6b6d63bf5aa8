//! The one grammar for a set of seeds, in every command, experiment file and the Python
//! package: `N` is seed N alone, `A..B` the seeds A to B with B excluded, `A..=B` with B
//! included. At least one and at most [`MAX_SEEDS`] seeds, each at most 2^32 - 1 (a world
//! seed keeps 32 bits of them).

use crate::scenario::limits::MAX_SEEDS;
use serde::{Deserialize, Serialize};

/// Seeds `start..end` (end excluded), never empty.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "SeedsText", into = "String")]
pub struct Seeds {
    start: u64,
    end: u64,
}

impl Seeds {
    /// The one seed `seed` (at most 2^32 - 1).
    pub fn one(seed: u64) -> Result<Seeds, String> {
        Self::range(seed, seed.saturating_add(1))
    }

    /// Seeds `start..end`, checked.
    pub fn range(start: u64, end: u64) -> Result<Seeds, String> {
        if start > u32::MAX as u64 || end > 1 << 32 {
            return Err(format!(
                "seeds {start}..{end} go above 2^32 - 1 (a world seed keeps 32 bits)"
            ));
        }
        if end <= start {
            return Err(format!("{start}..{end} holds no seed"));
        }
        if end - start > MAX_SEEDS {
            return Err(format!(
                "{start}..{end} holds {} seeds, at most {MAX_SEEDS}",
                end - start
            ));
        }
        Ok(Seeds { start, end })
    }

    /// The first seed.
    pub fn first(&self) -> u64 {
        self.start
    }

    /// How many seeds.
    pub fn len(&self) -> usize {
        (self.end - self.start) as usize
    }

    /// Never true: a set of seeds holds one at least.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The seeds in order.
    pub fn to_vec(&self) -> Vec<u64> {
        (self.start..self.end).collect()
    }
}

impl std::fmt::Display for Seeds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.len() == 1 {
            write!(f, "{}", self.start)
        } else {
            write!(f, "{}..={}", self.start, self.end - 1)
        }
    }
}

impl std::str::FromStr for Seeds {
    type Err = String;

    fn from_str(text: &str) -> Result<Seeds, String> {
        let number = |part: &str| -> Result<u64, String> {
            let n: u64 = part
                .trim()
                .parse()
                .map_err(|_| format!("'{part}' is not a seed (a whole number)"))?;
            if n > u32::MAX as u64 {
                return Err(format!("seed {n} is above 2^32 - 1"));
            }
            Ok(n)
        };
        let (start, end) = if let Some((a, b)) = text.split_once("..=") {
            (number(a)?, number(b)?.saturating_add(1))
        } else if let Some((a, b)) = text.split_once("..") {
            (number(a)?, number(b)?)
        } else {
            let a = number(text)?;
            (a, a + 1)
        };
        if end <= start {
            return Err(format!("'{text}' holds no seed"));
        }
        Self::range(start, end).map_err(|e| format!("'{text}': {e}"))
    }
}

impl From<Seeds> for String {
    fn from(s: Seeds) -> String {
        s.to_string()
    }
}

/// Seeds as an experiment file writes them: a number, or a range in a string.
#[derive(Deserialize)]
#[serde(untagged)]
enum SeedsText {
    One(u64),
    Text(String),
}

impl TryFrom<SeedsText> for Seeds {
    type Error = String;
    fn try_from(t: SeedsText) -> Result<Seeds, String> {
        match t {
            SeedsText::One(n) => Seeds::one(n),
            SeedsText::Text(s) => s.parse(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_grammar() {
        let seeds = |t: &str| t.parse::<Seeds>().map(|s| s.to_vec());
        assert_eq!(seeds("5"), Ok(vec![5]));
        assert_eq!(seeds("1..4"), Ok(vec![1, 2, 3]));
        assert_eq!(seeds("1..=4"), Ok(vec![1, 2, 3, 4]));
        assert_eq!(seeds(" 7 ..= 7 "), Ok(vec![7]));
        assert!(seeds("4..4").unwrap_err().contains("holds no seed"));
        assert!(seeds("x").unwrap_err().contains("not a seed"));
        assert!(seeds("4294967296").unwrap_err().contains("above 2^32 - 1"));
        assert!(seeds("0..10001").unwrap_err().contains("at most 10000"));
        assert_eq!(seeds("4294967295"), Ok(vec![u32::MAX as u64]));
        assert_eq!("1..=10".parse::<Seeds>().unwrap().to_string(), "1..=10");
        assert_eq!("3".parse::<Seeds>().unwrap().to_string(), "3");
    }
}
