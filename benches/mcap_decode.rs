//! Decoding speed of ROS 2 MCAP bags: a 1-hour 20 Hz bag (72k Odometry + 72k ObjectArray of 8
//! objects, zstd chunks) written at run time with our writer, then
//! (a) the `mcap` crate merely iterating and decompressing the raw messages (`MessageStream`, and
//!     the sans-I/O linear reader our reader is built on), and
//! (b) `ingest::mcap::read`: decoding into the canonical frame, on a rayon pool of 1 thread (the
//!     one-core figure) and of 2 threads (chunks decoded in parallel), and
//! (c) the CDR decoders alone on the already decompressed messages (no MCAP, no frame).
//! Throughput is in decoded objects (ObjectArray elements).
//!
//! `cargo bench --bench mcap_decode`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use mlcp_ingest::mcap::{self, WriteOptions};
use mlcp_ingest::ros2::map::{ObjectsDecoder, OdomDecoder};
use mlcp_ingest::ros2::msgdefs;
use mlcp_ingest::ros2::schema::compile_text;
use mlcp_ingest::ros2::synth::synthetic_frame;
use mlcp_ingest::ReadOptions;
use std::time::Duration;

// The binary's allocator (src/main.rs), so that the bench measures what the tool does.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

const OBJECTS: u64 = 72_000 * 8;

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("hour.mcap");
    let frame = synthetic_frame(3600.0, 20.0, 8, 42).expect("synthetic frame");
    mcap::write(&frame, &path, &WriteOptions::default()).expect("write bag");
    drop(frame);
    let file = std::fs::File::open(&path).expect("open");
    let map = unsafe { memmap2::Mmap::map(&file) }.expect("mmap");
    eprintln!("bag: {} bytes", map.len());

    let mut g = c.benchmark_group("mcap_decode_1h_20hz_8obj");
    g.sample_size(10).measurement_time(Duration::from_secs(15));
    g.throughput(Throughput::Elements(OBJECTS));
    g.bench_function("a_mcap_message_stream", |b| {
        b.iter(|| {
            let mut bytes = 0usize;
            for m in ::mcap::MessageStream::new(&map).expect("stream") {
                bytes += m.expect("message").data.len();
            }
            black_box(bytes)
        })
    });
    g.bench_function("a_mcap_sans_io_linear", |b| {
        b.iter(|| {
            use ::mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
            let mut r = LinearReader::new_with_options(
                LinearReaderOptions::default().with_validate_chunk_crcs(true),
            );
            let (mut fed, mut bytes) = (0usize, 0usize);
            while let Some(ev) = r.next_event() {
                match ev.expect("record") {
                    LinearReadEvent::ReadRequest(n) => {
                        let n = n.min(map.len() - fed);
                        r.insert(n).copy_from_slice(&map[fed..fed + n]);
                        r.notify_read(n);
                        fed += n;
                    }
                    LinearReadEvent::Record { data, opcode } => {
                        if opcode == 0x05 {
                            bytes += data.len();
                        }
                    }
                }
            }
            black_box(bytes)
        })
    });
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        g.bench_function(format!("b_read_into_frame_{threads}_thread"), |b| {
            b.iter(|| {
                pool.install(|| {
                    black_box(
                        mcap::read(&path, &ReadOptions::default())
                            .expect("read")
                            .frame
                            .len(),
                    )
                })
            })
        });
    }
    let msgs: Vec<(bool, Vec<u8>)> = ::mcap::MessageStream::new(&map)
        .expect("stream")
        .map(|m| {
            let m = m.expect("message");
            (m.channel.topic.ends_with("objects"), m.data.into_owned())
        })
        .collect();
    let odom = compile_text(msgdefs::ODOMETRY, &msgdefs::odometry_text()).expect("schema");
    let objs = compile_text(msgdefs::OBJECT_ARRAY, &msgdefs::object_array_text()).expect("schema");
    let mut od = OdomDecoder::new(&odom).expect("plan");
    let mut ob = ObjectsDecoder::new(&objs).expect("plan");
    g.bench_function("c_cdr_decode_only", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for (is_obj, data) in &msgs {
                if *is_obj {
                    ob.decode(data, &mut |_, o| acc += o.x + o.vx)
                        .expect("decode");
                } else {
                    acc += od.decode(data).expect("decode").x;
                }
            }
            black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
