//! The recorded channels of a run: the measurement columns of a run CSV.

use std::fmt;
use std::str::FromStr;

use super::Coordinate;

/// A recorded channel of a run, named by its run-CSV column (SI units).
///
/// The variants are declared in the alphabetical order of their column names,
/// so the derived `Ord` sorts a `BTreeMap<Channel, _>` exactly as the
/// `BTreeMap<String, _>` it replaced: the JSON documents keep their key order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Channel {
    /// `angle_rad`: angle theta from the downward vertical [rad].
    Angle,
    /// `stretch_m`: spring stretch r [m].
    Stretch,
    /// `theta_dot_rad_s`: angular rate theta' [rad/s] (a gyroscope or rotary sensor).
    ThetaDot,
    /// `x_m`: camera-tracked marker, horizontal [m] (pivot origin, x right).
    X,
    /// `y_m`: camera-tracked marker, vertical [m] (pivot origin, y up).
    Y,
}

/// A column name that is not one of the recorded channels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownChannel {
    /// The name as given.
    pub column: String,
}

impl fmt::Display for UnknownChannel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let known: Vec<&str> = Channel::ALL.iter().map(|c| c.as_str()).collect();
        write!(
            f,
            "unknown channel '{}': expected one of {}",
            self.column,
            known.join(", ")
        )
    }
}

impl std::error::Error for UnknownChannel {}

impl Channel {
    /// Every channel, in the order a run lists them (stretch, angle, rate, camera).
    pub const ALL: [Channel; 5] = [
        Channel::Stretch,
        Channel::Angle,
        Channel::ThetaDot,
        Channel::X,
        Channel::Y,
    ];

    /// The column name of the run CSV and of every JSON document.
    pub fn as_str(self) -> &'static str {
        match self {
            Channel::Angle => "angle_rad",
            Channel::Stretch => "stretch_m",
            Channel::ThetaDot => "theta_dot_rad_s",
            Channel::X => "x_m",
            Channel::Y => "y_m",
        }
    }

    /// SI unit of the values ("m", "rad" or "rad/s").
    pub fn unit(self) -> &'static str {
        match self {
            Channel::Stretch | Channel::X | Channel::Y => "m",
            Channel::Angle => "rad",
            Channel::ThetaDot => "rad/s",
        }
    }

    /// The coordinate the channel records directly, for the spring's own sensors.
    pub fn coordinate(self) -> Option<Coordinate> {
        match self {
            Channel::Stretch => Some(Coordinate::Stretch),
            Channel::Angle => Some(Coordinate::Angle),
            Channel::ThetaDot | Channel::X | Channel::Y => None,
        }
    }

    /// Whether the channel is a camera track coordinate (`x_m`, `y_m`).
    pub fn is_camera(self) -> bool {
        matches!(self, Channel::X | Channel::Y)
    }
}

impl Coordinate {
    /// The run-CSV channel that records this coordinate.
    pub fn channel(self) -> Channel {
        match self {
            Coordinate::Stretch => Channel::Stretch,
            Coordinate::Angle => Channel::Angle,
        }
    }
}

impl FromStr for Channel {
    type Err = UnknownChannel;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Channel::ALL
            .into_iter()
            .find(|c| c.as_str() == s)
            .ok_or_else(|| UnknownChannel {
                column: s.to_string(),
            })
    }
}

impl TryFrom<&str> for Channel {
    type Error = UnknownChannel;

    fn try_from(s: &str) -> Result<Self, Self::Error> {
        s.parse()
    }
}

// Display, serde and the plain-string schema (so the committed schemas and a
// map keyed by channel are unchanged).
crate::words::word_enum!(@serde Channel);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for c in Channel::ALL {
            assert_eq!(c.as_str().parse::<Channel>(), Ok(c));
            assert_eq!(Channel::try_from(c.as_str()), Ok(c));
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(json, format!("\"{}\"", c.as_str()));
            assert_eq!(serde_json::from_str::<Channel>(&json).unwrap(), c);
        }
    }

    #[test]
    fn order_is_the_order_of_the_names() {
        // A BTreeMap keyed by channel must list its keys as the string keys did.
        let mut by_enum = Channel::ALL.to_vec();
        by_enum.sort();
        let mut by_name = Channel::ALL.to_vec();
        by_name.sort_by_key(|c| c.as_str());
        assert_eq!(by_enum, by_name);
    }

    #[test]
    fn unknown_name_is_named_in_the_error() {
        let e = "stretch_mm".parse::<Channel>().unwrap_err();
        assert_eq!(e.column, "stretch_mm");
        let text = e.to_string();
        assert!(text.contains("'stretch_mm'"), "{text}");
        for c in Channel::ALL {
            assert!(text.contains(c.as_str()), "{text}");
        }
        let e = serde_json::from_str::<Channel>("\"angle\"").unwrap_err();
        assert!(e.to_string().contains("unknown channel 'angle'"), "{e}");
    }

    #[test]
    fn schema_is_a_plain_string() {
        let ours = schemars::schema_for!(Channel);
        let string = schemars::schema_for!(String);
        assert_eq!(ours, string);
        let map = schemars::schema_for!(std::collections::BTreeMap<Channel, f64>);
        let string_map = schemars::schema_for!(std::collections::BTreeMap<String, f64>);
        assert_eq!(map, string_map);
    }

    #[test]
    fn coordinates_map_to_their_channels() {
        for c in Channel::ALL {
            if let Some(k) = c.coordinate() {
                assert_eq!(k.channel(), c);
            }
        }
        assert_eq!(
            Coordinate::Stretch.channel().unit(),
            Coordinate::Stretch.unit()
        );
        assert_eq!(Coordinate::Angle.channel().unit(), Coordinate::Angle.unit());
    }
}
