//! The bridge between the physics and the FMI 2.0 layer (the `fmi2-layer`
//! crate): each unit as an [`fmi2_layer::FmuModel`], its variable table and
//! its packing. This is the only module of the crate that uses the layer; the
//! shared libraries that export the C symbols are the crates under `fmu/`.

pub mod motor;
pub mod plate;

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
