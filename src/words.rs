//! Enums written as one fixed word in files and JSON documents.
//!
//! A type that has `const ALL: [Self; N]` and `fn as_str(self) -> &'static str`
//! gets, from [`word_enum!`], `Display`, serde as that word, and the JSON
//! Schema of a plain string. The schema is the string's so that turning a
//! `String` field into the enum leaves the committed schemas as they were; the
//! words a field accepts are documented on the type.

use std::fmt;

/// A word that names none of an enum's values.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownWord {
    /// What the word was to name, e.g. "loss".
    pub what: &'static str,
    /// The word as given.
    pub word: String,
    /// The words that name a value.
    pub known: Vec<&'static str>,
}

impl fmt::Display for UnknownWord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown {} '{}': expected one of {}",
            self.what,
            self.word,
            self.known.join(", ")
        )
    }
}

impl std::error::Error for UnknownWord {}

/// `word_enum!(Type, "what")`: `FromStr` (error [`UnknownWord`]), `Display`,
/// serde and a plain-string schema from `Type::ALL` and `Type::as_str`.
/// `word_enum!(@serde Type)` leaves out `FromStr`, for a type with its own.
macro_rules! word_enum {
    ($t:ty, $what:literal) => {
        impl std::str::FromStr for $t {
            type Err = $crate::words::UnknownWord;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                <$t>::ALL
                    .into_iter()
                    .find(|v| v.as_str() == s)
                    .ok_or_else(|| $crate::words::UnknownWord {
                        what: $what,
                        word: s.to_string(),
                        known: <$t>::ALL.iter().map(|v| v.as_str()).collect(),
                    })
            }
        }
        $crate::words::word_enum!(@serde $t);
    };
    (@serde $t:ty) => {
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                // `pad`, so that a table's `{:<10}` widths apply.
                f.pad(self.as_str())
            }
        }
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.as_str())
            }
        }
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let s = <std::borrow::Cow<'de, str> as serde::Deserialize>::deserialize(d)?;
                s.parse().map_err(serde::de::Error::custom)
            }
        }
        impl schemars::JsonSchema for $t {
            fn inline_schema() -> bool {
                true
            }
            fn schema_name() -> std::borrow::Cow<'static, str> {
                <String as schemars::JsonSchema>::schema_name()
            }
            fn schema_id() -> std::borrow::Cow<'static, str> {
                <String as schemars::JsonSchema>::schema_id()
            }
            fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
                <String as schemars::JsonSchema>::json_schema(generator)
            }
        }
    };
}
pub(crate) use word_enum;

#[cfg(test)]
mod tests {
    /// A made-up enum of fixed words (the leaf knows no enum of the format).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Unit {
        Deg,
        Rad,
        Mm,
        M,
    }

    impl Unit {
        const ALL: [Unit; 4] = [Unit::Deg, Unit::Rad, Unit::Mm, Unit::M];
        fn as_str(self) -> &'static str {
            match self {
                Unit::Deg => "deg",
                Unit::Rad => "rad",
                Unit::Mm => "mm",
                Unit::M => "m",
            }
        }
    }

    crate::words::word_enum!(Unit, "sensor unit");

    #[test]
    fn words_round_trip_and_unknown_ones_are_named() {
        for u in Unit::ALL {
            let json = serde_json::to_string(&u).unwrap();
            assert_eq!(json, format!("\"{}\"", u.as_str()));
            assert_eq!(serde_json::from_str::<Unit>(&json).unwrap(), u);
            assert_eq!(u.as_str().parse::<Unit>(), Ok(u));
        }
        let e = "cm".parse::<Unit>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown sensor unit 'cm': expected one of deg, rad, mm, m"
        );
    }

    #[test]
    fn display_keeps_table_widths_and_schema_is_a_string() {
        assert_eq!(format!("[{:<5}]", Unit::Mm), "[mm   ]");
        assert_eq!(schemars::schema_for!(Unit), schemars::schema_for!(String));
    }
}
