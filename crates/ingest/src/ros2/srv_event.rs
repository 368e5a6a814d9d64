//! rosbag2 stores a service-event topic (`pkg/srv/Type_Event`) with the service's own `.srv` text
//! (request, `---`, response) as its schema, not the event message's definition. This builds
//! that definition, as rosidl generates it, so the event decodes like any message:
//! `service_msgs/ServiceEventInfo info`, `Type_Request[<=1] request`, `Type_Response[<=1]
//! response`.

use super::schema::{compile_text, Layout, SchemaError};
use std::borrow::Cow;

/// Compiles the schema of type `name` for decoding, service events included (their `pkg/srv/`
/// name is compiled as `pkg/msg/`, which only the name resolution sees).
pub fn compile(name: &str, text: &str) -> Result<Layout, SchemaError> {
    match message_text(name, text) {
        Cow::Borrowed(t) => compile_text(name, t),
        Cow::Owned(t) => compile_text(&name.replacen("/srv/", "/msg/", 1), &t),
    }
}

/// `service_msgs/msg/ServiceEventInfo` (ROS 2 Iron and later).
const SERVICE_EVENT_INFO: &str = "uint8 REQUEST_SENT = 0\n\
uint8 REQUEST_RECEIVED = 1\n\
uint8 RESPONSE_SENT = 2\n\
uint8 RESPONSE_RECEIVED = 3\n\
uint8 event_type\n\
builtin_interfaces/Time stamp\n\
char[16] client_gid\n\
int64 sequence_number\n";

const SEPARATOR: &str =
    "================================================================================\n";

/// The schema text to compile for type `name`: for a service event whose text is a `.srv`
/// definition, the event message built from it; anything else as it is.
pub fn message_text<'a>(name: &str, text: &'a str) -> Cow<'a, str> {
    let Some(base) = name.strip_suffix("_Event").filter(|b| b.contains("/srv/")) else {
        return Cow::Borrowed(text);
    };
    // The `.srv` part ends where the first dependency section (`===…` then `MSG: `) starts.
    let (srv, deps) = match text.find("\n===") {
        Some(i) => (&text[..=i], &text[i + 1..]),
        None => (text, ""),
    };
    let mut parts = srv.splitn(2, "\n---");
    let (Some(request), Some(response)) = (parts.next(), parts.next()) else {
        return Cow::Borrowed(text);
    };
    let response = response.strip_prefix('\n').unwrap_or(response);
    let short = base.rsplit('/').next().unwrap_or(base);
    let pkg = base.split('/').next().unwrap_or(base);
    let mut out = format!(
        "service_msgs/ServiceEventInfo info\n{short}_Request[<=1] request\n{short}_Response[<=1] response\n"
    );
    for (ty, body) in [
        (
            "service_msgs/ServiceEventInfo".to_string(),
            SERVICE_EVENT_INFO,
        ),
        (format!("{pkg}/{short}_Request"), request),
        (format!("{pkg}/{short}_Response"), response),
    ] {
        out.push_str(SEPARATOR);
        out.push_str(&format!("MSG: {ty}\n{body}\n"));
    }
    out.push_str(deps);
    Cow::Owned(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_srv_text_becomes_the_event_message() {
        let l = compile("test_msgs/srv/Basic_Event", "int8 a\n---\nstring b\n").unwrap();
        let names: Vec<&str> = l.root().fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["info", "request", "response"]);
        let untouched = "int8 a\n";
        assert_eq!(message_text("p/msg/M", untouched), untouched);
        assert_eq!(message_text("p/srv/X_Event", untouched), untouched);
    }
}
