//! `config/reconstruct.toml`: the `[registration]`, `[support]` and `[mesh]` tables of the
//! reconstruction process (and of `autodidact reconstruct`). Every key is optional; unknown
//! tables and keys are errors naming the file and the key.

use std::path::Path;

use mesh::MeshConfig;
use serde::{Deserialize, Serialize};
use shared_types::config::{ConfigError, Validate, Validator};

use crate::RegistrationConfig;
use crate::session_job::JobConfig;
use crate::support::SupportConfig;

/// The whole file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReconstructConfig {
    pub registration: RegistrationConfig,
    pub support: SupportConfig,
    pub mesh: MeshConfig,
}

impl Validate for ReconstructConfig {
    fn validate(&self, v: &mut Validator) {
        v.section("registration", |v| self.registration.validate(v));
        v.section("support", |v| self.support.validate(v));
        v.section("mesh", |v| self.mesh.validate(v));
    }
}

impl ReconstructConfig {
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        shared_types::config::load(file)
    }

    pub fn job(&self) -> JobConfig {
        JobConfig {
            registration: self.registration.clone(),
            support: self.support.clone(),
            mesh: self.mesh.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_file_is_the_defaults() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/reconstruct.toml");
        assert_eq!(
            ReconstructConfig::load(&file).unwrap(),
            ReconstructConfig::default()
        );
    }

    #[test]
    fn unknown_keys_and_bad_values_name_the_key() {
        let e = shared_types::config::parse::<ReconstructConfig>(
            "[mesh]\nvoxel_mm = 2\n",
            Path::new("r.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("voxel_mm"), "{e}");
        let e = shared_types::config::parse::<ReconstructConfig>(
            "[registration]\naxis = \"w\"\n",
            Path::new("r.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("registration.axis"), "{e}");
    }
}
