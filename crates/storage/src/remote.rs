//! Objects in storage: a store per bucket (or host) built from the URL and the cloud's standard
//! environment (`object_store`'s `from_env` builders), kept for the process; blocking calls
//! (list, head, get, ranges, put, delete) run on one small tokio runtime.

use super::{redact, StorageError};
use bytes::Bytes;
use futures::{StreamExt, TryStreamExt};
use object_store::path::Path as ObjPath;
use object_store::{ObjectMeta, ObjectStore, ObjectStoreExt, PutPayload, RetryConfig};
use std::collections::HashMap;
use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

/// Ranged requests in flight at once for one object.
const PARALLEL_RANGES: usize = 8;

/// An object or a prefix in a store.
#[derive(Clone)]
pub struct Remote {
    /// `scheme://bucket` (or `https://host`), as the user wrote it.
    base: String,
    /// The key or prefix inside the bucket, without a leading `/`.
    key: String,
    store: Arc<dyn ObjectStore>,
}

impl std::fmt::Debug for Remote {
    // Not derived: a store's Debug output may show its configuration.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Remote({})", self.display())
    }
}

/// Bytes fetched from storage by this process (for benchmarks and tests of ranged reads).
pub static BYTES_FETCHED: AtomicU64 = AtomicU64::new(0);

fn runtime() -> &'static tokio::runtime::Runtime {
    static RT: OnceLock<tokio::runtime::Runtime> = OnceLock::new();
    RT.get_or_init(|| {
        tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .thread_name("mlcp-audit-io")
            .enable_all()
            .build()
            .expect("the I/O runtime starts (threads and timers)")
    })
}

/// Runs `f` to completion on the I/O runtime.
pub fn block_on<F: std::future::Future>(f: F) -> F::Output {
    runtime().block_on(f)
}

fn stores() -> &'static Mutex<HashMap<String, Arc<dyn ObjectStore>>> {
    static S: OnceLock<Mutex<HashMap<String, Arc<dyn ObjectStore>>>> = OnceLock::new();
    S.get_or_init(Default::default)
}

/// Fewer retries than `object_store`'s default (10 over 3 minutes): a bad endpoint or missing
/// credentials should be reported within a minute.
fn retry() -> RetryConfig {
    RetryConfig {
        max_retries: 4,
        retry_timeout: Duration::from_secs(60),
        ..RetryConfig::default()
    }
}

fn build_store(base: &str) -> Result<Arc<dyn ObjectStore>, StorageError> {
    use object_store::{aws, azure, gcp, http};
    let fail = |e: object_store::Error| StorageError::new(base, describe(&e));
    let store: Arc<dyn ObjectStore> = if base.starts_with("s3://") {
        Arc::new(
            aws::AmazonS3Builder::from_env()
                .with_url(base)
                .with_retry(retry())
                .build()
                .map_err(fail)?,
        )
    } else if base.starts_with("gs://") {
        Arc::new(
            gcp::GoogleCloudStorageBuilder::from_env()
                .with_url(base)
                .with_retry(retry())
                .build()
                .map_err(fail)?,
        )
    } else if base.starts_with("az://") || base.starts_with("abfs://") {
        Arc::new(
            azure::MicrosoftAzureBuilder::from_env()
                .with_url(base)
                .with_retry(retry())
                .build()
                .map_err(fail)?,
        )
    } else {
        // A plain `http://` location is the user's explicit choice (object_store refuses
        // unencrypted URLs unless told).
        let options =
            object_store::ClientOptions::new().with_allow_http(base.starts_with("http://"));
        Arc::new(
            http::HttpBuilder::new()
                .with_url(base)
                .with_client_options(options)
                .with_retry(retry())
                .build()
                .map_err(fail)?,
        )
    };
    Ok(store)
}

/// An `object_store` error in one line, without credentials.
fn describe(e: &object_store::Error) -> String {
    match e {
        object_store::Error::NotFound { .. } => "no such object".into(),
        other => {
            // The source chain holds the server's answer (e.g. NoSuchBucket).
            let mut s = other.to_string();
            let mut src = std::error::Error::source(other);
            while let Some(c) = src {
                let m = c.to_string();
                if !s.contains(&m) {
                    s.push_str(": ");
                    s.push_str(&m);
                }
                src = c.source();
            }
            redact(&one_line(&s))
        }
    }
}

/// A message on one line: an S3 or Azure XML error body shortened to its code and message.
fn one_line(s: &str) -> String {
    let tag = |t: &str| {
        let open = format!("<{t}>");
        let from = s.find(&open)? + open.len();
        let to = s[from..].find(&format!("</{t}>"))? + from;
        Some(
            s[from..to]
                .trim_start_matches("<![CDATA[")
                .trim_end_matches("]]>")
                .trim()
                .to_string(),
        )
    };
    let head = s.find("<?xml").map_or(s, |i| &s[..i]);
    let mut out: String = head.split_whitespace().collect::<Vec<_>>().join(" ");
    if let Some(code) = tag("Code") {
        out = format!("{} {code}", out.trim_end_matches(':'));
        if let Some(m) = tag("Message") {
            // Azure's message carries its RequestId and Time on lines of their own.
            let m = m.split_whitespace().collect::<Vec<_>>().join(" ");
            out = format!("{out}: {m}");
        }
    }
    out
}

/// True when the environment names AWS credentials of some kind (keys, a web identity, a
/// container role, or unsigned requests); otherwise `object_store` asks the instance metadata
/// service.
fn aws_credentials_in_env() -> bool {
    [
        "AWS_ACCESS_KEY_ID",
        "AWS_WEB_IDENTITY_TOKEN_FILE",
        "AWS_CONTAINER_CREDENTIALS_RELATIVE_URI",
        "AWS_CONTAINER_CREDENTIALS_FULL_URI",
        "AWS_SKIP_SIGNATURE",
    ]
    .iter()
    .any(|v| std::env::var_os(v).is_some())
}

impl Remote {
    /// Parses `scheme://bucket/key…` and gets (or builds) the bucket's store.
    pub fn parse(s: &str) -> Result<Remote, StorageError> {
        let (scheme, rest) = s
            .split_once("://")
            .ok_or_else(|| StorageError::new(s, "not a URL"))?;
        let (bucket, key) = rest.split_once('/').unwrap_or((rest, ""));
        if bucket.is_empty() {
            return Err(StorageError::new(s, "the URL names no bucket or host"));
        }
        let base = format!("{scheme}://{bucket}");
        let store = {
            let mut cache = stores().lock().unwrap_or_else(|p| p.into_inner());
            match cache.get(&base) {
                Some(st) => st.clone(),
                None => {
                    let st = build_store(&base)?;
                    cache.insert(base.clone(), st.clone());
                    st
                }
            }
        };
        Ok(Remote {
            base,
            key: key.trim_matches('/').to_string(),
            store,
        })
    }

    /// `scheme://bucket/key`.
    pub fn display(&self) -> String {
        if self.key.is_empty() {
            self.base.clone()
        } else {
            format!("{}/{}", self.base, self.key)
        }
    }

    /// The key inside the bucket.
    pub fn key(&self) -> &str {
        &self.key
    }

    /// `self/rel`.
    pub fn join(&self, rel: &str) -> Remote {
        let rel = rel.trim_matches('/');
        Remote {
            key: if self.key.is_empty() {
                rel.to_string()
            } else {
                format!("{}/{rel}", self.key)
            },
            ..self.clone()
        }
    }

    /// The object at another key of the same bucket.
    pub fn with_key(&self, key: &str) -> Remote {
        Remote {
            key: key.trim_matches('/').to_string(),
            ..self.clone()
        }
    }

    fn path(&self) -> ObjPath {
        ObjPath::from(self.key.as_str())
    }

    fn err(&self, e: &object_store::Error) -> StorageError {
        let mut msg = describe(e);
        if self.base.starts_with("s3://") && !aws_credentials_in_env() {
            msg = format!(
                "no AWS credentials: none in the environment (AWS_ACCESS_KEY_ID and \
                 AWS_SECRET_ACCESS_KEY, AWS_WEB_IDENTITY_TOKEN_FILE, container credentials) and \
                 none from the instance metadata service ({msg})"
            );
        }
        StorageError::new(&self.display(), msg)
    }

    /// The object's metadata; `None` when there is no object at this key.
    pub fn head(&self) -> Result<Option<ObjectMeta>, StorageError> {
        match block_on(self.store.head(&self.path())) {
            Ok(m) => Ok(Some(m)),
            Err(object_store::Error::NotFound { .. }) => Ok(None),
            Err(e) => Err(self.err(&e)),
        }
    }

    /// Every object under this prefix (recursively), in key order.
    pub fn list(&self) -> Result<Vec<ObjectMeta>, StorageError> {
        let prefix = (!self.key.is_empty()).then(|| self.path());
        let mut all: Vec<ObjectMeta> =
            block_on(self.store.list(prefix.as_ref()).try_collect()).map_err(|e| self.err(&e))?;
        all.sort_by(|a, b| a.location.as_ref().cmp(b.location.as_ref()));
        Ok(all)
    }

    /// The object itself when there is one at this key, else everything under it as a prefix.
    /// An empty prefix is an error naming it.
    pub fn objects(&self) -> Result<Vec<ObjectMeta>, StorageError> {
        if !self.key.is_empty() {
            if let Some(m) = self.head()? {
                return Ok(vec![m]);
            }
        }
        let all = match self.list() {
            Ok(all) => all,
            // An http(s) server without WebDAV cannot list: say first that the object is missing.
            Err(e) if !self.key.is_empty() => {
                return Err(StorageError::new(
                    &self.display(),
                    format!(
                        "no object at this key, and it cannot be listed as a prefix ({})",
                        e.message
                    ),
                ))
            }
            Err(e) => return Err(e),
        };
        if all.is_empty() {
            return Err(StorageError::new(
                &self.display(),
                "no object at this key and none under it as a prefix",
            ));
        }
        Ok(all)
    }

    /// The whole object.
    pub fn get(&self) -> Result<Bytes, StorageError> {
        let b = block_on(async { self.store.get(&self.path()).await?.bytes().await })
            .map_err(|e| self.err(&e))?;
        BYTES_FETCHED.fetch_add(b.len() as u64, Ordering::Relaxed);
        Ok(b)
    }

    /// The bytes of each range, one request per range, [`PARALLEL_RANGES`] at a time.
    pub fn get_ranges(&self, ranges: &[Range<u64>]) -> Result<Vec<Bytes>, StorageError> {
        let path = self.path();
        let store = &self.store;
        let got: Vec<Bytes> = block_on(
            futures::stream::iter(ranges.iter().cloned())
                .map(|r| store.get_range(&path, r))
                .buffered(PARALLEL_RANGES)
                .try_collect(),
        )
        .map_err(|e| self.err(&e))?;
        let n: usize = got.iter().map(Bytes::len).sum();
        BYTES_FETCHED.fetch_add(n as u64, Ordering::Relaxed);
        Ok(got)
    }

    /// The bytes of one range.
    pub fn get_range(&self, range: Range<u64>) -> Result<Bytes, StorageError> {
        let mut v = self.get_ranges(std::slice::from_ref(&range))?;
        v.pop()
            .ok_or_else(|| StorageError::new(&self.display(), format!("no bytes for {range:?}")))
    }

    /// Writes the object whole (a PUT: readers see the old object or the new one).
    pub fn put(&self, data: Vec<u8>) -> Result<(), StorageError> {
        block_on(self.store.put(&self.path(), PutPayload::from(data)))
            .map(|_| ())
            .map_err(|e| self.err(&e))
    }

    /// Deletes the object (no error when it is gone already).
    pub fn delete(&self) -> Result<(), StorageError> {
        match block_on(self.store.delete(&self.path())) {
            Ok(()) | Err(object_store::Error::NotFound { .. }) => Ok(()),
            Err(e) => Err(self.err(&e)),
        }
    }
}

/// An object read by ranges, for [`mlcp_ingest::mcap_ranged`].
pub struct RangedObject<'a> {
    pub remote: &'a Remote,
    pub size: u64,
}

impl mlcp_ingest::mcap_ranged::RangeSource for RangedObject<'_> {
    fn size(&self) -> u64 {
        self.size
    }

    fn fetch(&self, ranges: &[Range<u64>]) -> Result<Vec<Bytes>, String> {
        self.remote.get_ranges(ranges).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xml_error_bodies_become_one_line() {
        let s = "Error performing list request: Server returned 404 Not Found: <?xml version=\"1.0\"?>\n<Error>\n  <Code>NoSuchBucket</Code>\n  <Message><![CDATA[The specified bucket does not exist]]></Message>\n</Error>";
        assert_eq!(
            one_line(s),
            "Error performing list request: Server returned 404 Not Found NoSuchBucket: The specified bucket does not exist"
        );
        assert_eq!(one_line("a\n  b"), "a b");
        // Azure's message holds its request id and time on lines of their own.
        let az = "Server returned 404 Not Found: <?xml version=\"1.0\"?><Error><Code>ContainerNotFound</Code><Message>The specified container does not exist.\nRequestId:9c1e\nTime:2026-12-25T11:00:00.000Z</Message></Error>";
        assert_eq!(
            one_line(az),
            "Server returned 404 Not Found ContainerNotFound: The specified container does not exist. RequestId:9c1e Time:2026-12-25T11:00:00.000Z"
        );
    }

    #[test]
    fn urls_name_bucket_and_key() {
        let r = Remote::parse("s3://bucket/a/b/").unwrap();
        assert_eq!(r.display(), "s3://bucket/a/b");
        assert_eq!(r.join("c.mcap").display(), "s3://bucket/a/b/c.mcap");
        assert_eq!(r.with_key("x").display(), "s3://bucket/x");
        assert!(Remote::parse("s3:///k")
            .unwrap_err()
            .to_string()
            .contains("no bucket"));
    }
}
