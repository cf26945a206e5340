//! The value types a ward gives missions, registered with `bt`'s generic ones: a location's
//! name, an instrument's id, a pose and a place (either). `check` resolves locations and
//! items against the ward; the blackboard holds them as text and lists of numbers.

use crate::bt::{DomainType, Held, ValueType};

/// The name of a location in the ward's library.
pub const LOCATION: ValueType = ValueType::Domain(&DomainType {
    name: "location",
    shown: "location",
    doc: "the name of a location in the ward's `locations.yaml`",
    held: Held::Text,
    cpp: "std::string",
    accepts: &["string"],
});

/// The id of an instrument in the template library.
pub const ITEM: ValueType = ValueType::Domain(&DomainType {
    name: "item",
    shown: "item",
    doc: "the id of an instrument in the ward's template library",
    held: Held::Text,
    cpp: "std::string",
    accepts: &["string"],
});

/// `[x, y, theta]` in map metres and radians.
pub const POSE: ValueType = ValueType::Domain(&DomainType {
    name: "pose",
    shown: "pose",
    doc: "`[x, y, theta]`: map metres and radians",
    held: Held::Numbers,
    cpp: "std::vector<double>",
    accepts: &[],
});

/// Where to go: a location's name, or a pose `[x, y, theta]`.
pub const PLACE: ValueType = ValueType::Domain(&DomainType {
    name: "place",
    shown: "location or pose",
    doc: "where to go: a location's name, or a pose `[x, y, theta]`",
    held: Held::TextOrNumbers,
    cpp: "std::string",
    accepts: &["string", "location", "pose"],
});

/// The ward's types, in the reference's order.
pub const TYPES: [ValueType; 4] = [LOCATION, ITEM, POSE, PLACE];
