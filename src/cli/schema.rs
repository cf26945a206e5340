//! `errand schema KIND`: the JSON Schema of a file kind, for editors (yaml-language-server's
//! `# yaml-language-server: $schema=...`), generated from the declarations `check` uses.

use std::process::ExitCode;

use super::Outcome;

/// Which file's schema.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Kind {
    /// A YAML mission.
    Mission,
    /// `locations.yaml`: the ward.
    Locations,
    /// `templates/library.yaml`: the instrument library.
    Library,
    /// A scenario for dry runs.
    Scenario,
    /// A fault profile for dry-run studies (`sim --faults`).
    Faults,
}

/// Print the JSON Schema of a file kind.
#[derive(clap::Args)]
pub struct SchemaArgs {
    /// The file kind.
    kind: Kind,
}

/// The schema of `kind`, as `errand schema` prints it.
pub fn of(kind: Kind) -> serde_json::Value {
    use errand::yaml::format::schema;
    match kind {
        Kind::Mission => errand::mission::schema::schema(errand::actions::ROBOT_ACTIONS),
        Kind::Locations => schema(
            errand::world::LOCATIONS_FORMAT,
            "urn:errand:schema:locations",
            "errand locations.yaml",
        ),
        Kind::Library => schema(
            errand::vision::library::FORMAT,
            "urn:errand:schema:library",
            "errand template library",
        ),
        Kind::Scenario => schema(
            errand::sim::SCENARIO_FORMAT,
            "urn:errand:schema:scenario",
            "errand scenario",
        ),
        Kind::Faults => schema(
            errand::study::profile::FORMAT,
            "urn:errand:schema:faults",
            "errand fault profile",
        ),
    }
}

/// The schema, pretty-printed, on stdout.
pub fn schema(a: &SchemaArgs) -> Outcome {
    let text = serde_json::to_string_pretty(&of(a.kind)).unwrap_or_default();
    outln!("{text}");
    Ok(ExitCode::SUCCESS)
}
