//! The file-system path of the `fmuResourceLocation` URI given to `fmi2Instantiate` (FMI 2.0.4,
//! section 2.1.5: a URI according to RFC 3986 of the unpacked `resources/` folder, in
//! practice a `file:` URI).
//!
//! Accepted: `file:///abs/path`, `file:/abs/path` and `file://localhost/abs/path` (the path
//! percent-decoded; on Windows also `file:///C:/path`), and a plain absolute path as some
//! importers pass it. Refused: another scheme, another host, a relative path, a decoded path
//! that is not UTF-8.

use std::path::PathBuf;

/// The file-system path of an `fmuResourceLocation` URI. Accepts `file:///abs/path`,
/// `file:/abs/path` and `file://localhost/abs/path` (percent-decoded; on Windows also
/// `file:///C:/path`), and a plain absolute path as some importers pass it.
pub fn resource_path_from_uri(uri: &str) -> Result<PathBuf, String> {
    let path = match uri.get(..5) {
        Some(scheme) if scheme.eq_ignore_ascii_case("file:") => {
            let rest = &uri[5..];
            match rest.strip_prefix("//") {
                Some(after_authority) => {
                    let slash = after_authority.find('/').ok_or_else(|| {
                        "a file URI needs an absolute path after the host".to_owned()
                    })?;
                    let host = &after_authority[..slash];
                    if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
                        return Err(format!(
                            "host \"{host}\" is not supported (only an empty host or localhost)"
                        ));
                    }
                    percent_decode(&after_authority[slash..])?
                }
                None if rest.starts_with('/') => percent_decode(rest)?,
                None => return Err("a file URI needs an absolute path".to_owned()),
            }
        }
        _ if uri.starts_with('/') => uri.to_owned(),
        _ => {
            return Err(
                "only file URIs (file:///path, file:/path, file://localhost/path) are supported"
                    .to_owned(),
            );
        }
    };
    let path = if cfg!(windows) {
        let bytes = path.as_bytes();
        if bytes.len() >= 3
            && bytes[0] == b'/'
            && bytes[1].is_ascii_alphabetic()
            && bytes[2] == b':'
        {
            path[1..].to_owned()
        } else {
            path
        }
    } else {
        path
    };
    Ok(PathBuf::from(path))
}

/// Decodes `%XX` escapes (RFC 3986, section 2.1); a `%` not followed by two hex digits stays
/// as it is.
fn percent_decode(text: &str) -> Result<String, String> {
    percent_encoding::percent_decode_str(text)
        .decode_utf8()
        .map(|path| path.into_owned())
        .map_err(|_| "the decoded path is not UTF-8".to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resource_uris_are_decoded() {
        for (uri, path) in [
            ("file:///tmp/a%20b/resources", "/tmp/a b/resources"),
            ("file:/tmp/x/resources/", "/tmp/x/resources/"),
            ("file://localhost/tmp/x", "/tmp/x"),
            ("FILE://LOCALHOST/tmp/x", "/tmp/x"),
            ("file:///tmp/%C3%A9t%C3%A9", "/tmp/été"),
            ("file:///tmp/100%", "/tmp/100%"),
            ("file:///tmp/%zz%4", "/tmp/%zz%4"),
            ("file:///tmp/a%2Fb", "/tmp/a/b"),
            ("/tmp/plain", "/tmp/plain"),
        ] {
            assert_eq!(
                resource_path_from_uri(uri).unwrap(),
                PathBuf::from(path),
                "{uri}"
            );
        }
        for uri in [
            "file://server/share/x",
            "http://x/y",
            "file:relative/path",
            "relative",
            "file://",
            "file:///%FF",
        ] {
            assert!(resource_path_from_uri(uri).is_err(), "{uri}");
        }
    }
}
