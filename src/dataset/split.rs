//! The splits of a dataset: what is fitted on, watched during training and held out.

/// Which split a sequence or a style-map entry is in. Serialised lower-case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Fitted on.
    Train,
    /// Watched during training (same side of the data as training).
    Val,
    /// Held out: whole clips, styles and real garments never seen in training.
    Test,
}

impl Split {
    /// Every split, in order.
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];

    /// The serialised name: `train`, `val` or `test`.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }

    /// Parses a split name; `all` (every split) is `None`.
    pub fn parse_or_all(name: &str) -> crate::Result<Option<Split>> {
        if name == "all" {
            return Ok(None);
        }
        Split::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .map(Some)
            .ok_or_else(|| {
                crate::Error::InvalidArgument(format!(
                    "split `{name}`: use train, val, test or all"
                ))
            })
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_names_are_the_serialised_ones() {
        for s in Split::ALL {
            assert_eq!(
                serde_json::to_string(&s).unwrap(),
                format!("\"{}\"", s.name())
            );
            assert_eq!(Split::parse_or_all(s.name()).unwrap(), Some(s));
        }
        assert_eq!(Split::parse_or_all("all").unwrap(), None);
        assert!(Split::parse_or_all("dev").is_err());
    }
}
