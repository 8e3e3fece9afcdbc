//! The bridge between the physics and the FMI 2.0 layer (the `fmi2-layer`
//! crate): each unit as an [`fmi2_layer::FmuModel`], its variable table and
//! its packing. This is the only module of the crate that uses the layer; the
//! shared libraries that export the C symbols are the crates under `fmu/`.

pub mod motor;
pub mod plate;

use fmi2_layer::model::ModelError;

// The adapters' conversions of the physics' typed errors into the layer's
// ModelError (whose kind the layer maps to the fmi2Status, in
// `fmi2_layer::failure`); the texts are the errors' Display.

/// An invalid configuration (a parameter set, the packed document): fmi2Error.
impl From<crate::config::ConfigError> for ModelError {
    fn from(e: crate::config::ConfigError) -> Self {
        ModelError::Error(e.to_string())
    }
}

/// Parameters the drive refuses: fmi2Error.
impl From<crate::drive::ParameterError> for ModelError {
    fn from(e: crate::drive::ParameterError) -> Self {
        ModelError::Error(e.to_string())
    }
}

/// A failed integration: the integrators roll the state back to where the
/// call started, so the model is unchanged, but the run cannot go on as
/// asked: a terminating discard (fmi2Discard, StepFailed in fmi2DoStep).
impl From<crate::integrators::IntegrationError> for ModelError {
    fn from(e: crate::integrators::IntegrationError) -> Self {
        ModelError::Terminate(e.to_string())
    }
}

/// Why an FMU could not be packed (`plate fmu`, `plate drive-fmu`); the
/// kind decides the command's exit status (3, 4, 5).
#[derive(Debug, thiserror::Error)]
pub enum PackError {
    /// The plate's configuration is invalid.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// The drive's parameters are invalid.
    #[error(transparent)]
    Parameters(#[from] crate::drive::ParameterError),
    /// The plate cannot be assembled for modelDescription.xml's nominals.
    #[error("cannot build the model: {0}")]
    Assembly(#[from] crate::model::AssemblyError),
    /// modelDescription.xml cannot be written from the variable table.
    #[error("{0}")]
    Description(String),
    /// The shared library cannot be found or read, or the archive written.
    #[error("{0}")]
    Io(String),
}

/// Write an FMU archive to `out`: the description of `info`, the shared
/// library at `lib` (read here), one resource file `(name, bytes)` and the
/// documentation page. What `plate fmu` and `plate drive-fmu` share.
pub(crate) fn pack_archive(
    out: &std::path::Path,
    info: &fmi2_layer::model::ModelInfo,
    lib: Result<std::path::PathBuf, String>,
    resource: (&str, Vec<u8>),
    documentation_html: String,
) -> Result<(), PackError> {
    let xml = fmi2_layer::model_description::model_description_xml(info, fmi2_layer::LOG_CATEGORIES)
        .map_err(PackError::Description)?;
    let lib = lib.map_err(PackError::Io)?;
    let so = std::fs::read(&lib).map_err(|e| PackError::Io(format!("cannot read {}: {e}", lib.display())))?;
    fmi2_layer::archive::write_fmu(
        out,
        &fmi2_layer::archive::FmuFiles {
            model_description: &xml,
            model_identifier: &info.model_identifier,
            library: &so,
            resources: vec![(resource.0.to_string(), resource.1)],
            documentation_html: Some(documentation_html),
        },
    )
    .map_err(PackError::Io)
}

/// The text of the resource file `file` (`what` names it in the error) in
/// the folder fmi2Instantiate was given.
pub(crate) fn read_resource(
    resources: &std::path::Path,
    file: &str,
    what: &str,
) -> Result<(std::path::PathBuf, String), ModelError> {
    let path = resources.join(file);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("cannot read {what} {}: {e}", path.display()))?;
    Ok((path, text))
}

/// Encode a model's FMU state (serde-derived, postcard). The FMI layer puts
/// the bytes in its versioned, GUID-bound, checksummed envelope.
pub(crate) fn encode_state<T: serde::Serialize>(state: &T) -> Vec<u8> {
    postcard::to_stdvec(state).expect("an FMU state encodes")
}

/// Decode a model's FMU state of [`encode_state`]: every byte used, none
/// read beyond `bytes` (postcard never preallocates more than the input can
/// hold). The caller still checks the values.
pub(crate) fn decode_state<'a, T: serde::Deserialize<'a>>(bytes: &'a [u8]) -> Result<T, String> {
    let (state, rest) = postcard::take_from_bytes(bytes).map_err(|e| match e {
        postcard::Error::DeserializeUnexpectedEnd => "FMU state is truncated".to_string(),
        e => format!("FMU state does not decode: {e}"),
    })?;
    if !rest.is_empty() {
        return Err(format!("FMU state has {} trailing bytes", rest.len()));
    }
    Ok(state)
}

/// A GUID in the 8-4-4-4-12 form from two FNV-1a hashes of `text`: any
/// change of the text changes it.
pub fn guid_of(text: &str) -> String {
    let h1 = fmi2_layer::fmustate::fnv1a64(text.as_bytes());
    let h2 = fmi2_layer::fmustate::fnv1a64(format!("{text}#2").as_bytes());
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        h1 >> 32,
        (h1 >> 16) & 0xffff,
        h1 & 0xffff,
        h2 >> 48,
        h2 & 0xffff_ffff_ffff
    )
}

/// The shared library `file` to pack: the path in the environment variable
/// `env`, else `file` beside the running executable or one folder up (cargo
/// puts the libraries in `target/<profile>/`, test executables in
/// `target/<profile>/deps/`).
pub fn find_library(file: &str, env: &str) -> Result<std::path::PathBuf, String> {
    if let Ok(p) = std::env::var(env) {
        let p = std::path::PathBuf::from(p);
        return if p.is_file() { Ok(p) } else { Err(format!("{env}={} is not a file", p.display())) };
    }
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate the running executable: {e}"))?;
    let dir = exe.parent().ok_or("executable has no folder")?;
    for cand in [dir.join(file), dir.join("..").join(file)] {
        if cand.is_file() {
            return Ok(cand);
        }
    }
    Err(format!("{file} not found beside {} (build it with `cargo build --release`, or set {env})", exe.display()))
}
