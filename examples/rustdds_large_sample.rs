//! Minimal reproducer of the RustDDS 0.15 large-sample problem (docs/upstream/
//! rustdds_fragmentation.md): one reliable sample larger than the reader's socket receive
//! buffer, RustDDS to RustDDS over loopback, takes seconds to minutes to arrive, and the
//! writer's next sample to that reader waits behind it. Plain RustDDS, no ros2-client.
//!
//! ```text
//! cargo build --release --example rustdds_large_sample
//! ../shared/dds/in-netns target/release/examples/rustdds_large_sample 1000000 500000 1500000 3000000
//! #                                                                  ^ reader SO_RCVBUF, then sample sizes (bytes)
//! ```
//!
//! Run it only inside a network namespace with only loopback (`in-netns` above): every
//! participant is also limited to 127.0.0.1. No timing is asserted; it prints what it saw.

use std::net::IpAddr;
use std::time::{Duration, Instant};

use rustdds::policy::{History, Reliability};
use rustdds::{DomainParticipantBuilder, QosPolicyBuilder, TopicKind};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
struct Blob {
    seq: u32,
    data: Vec<u8>,
}

fn main() {
    // RUSTDDS_REPRO_RSI=1: write every sample with a related_sample_identity (what a service
    // reply of ros2-client carries), which RustDDS sends as inline QoS of every DATA/DATA_FRAG.
    let with_rsi = std::env::var_os("RUSTDDS_REPRO_RSI").is_some();
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("byte counts")).collect();
    let (rcvbuf, sizes) = args.split_first().expect("usage: rustdds_large_sample RCVBUF SIZE...");
    let lo = [IpAddr::from([127, 0, 0, 1])];
    let dp_w = DomainParticipantBuilder::new(77).with_only_networks(lo).build().expect("writer participant");
    let dp_r = DomainParticipantBuilder::new(77)
        .with_only_networks(lo)
        .socket_receive_buffer_size(*rcvbuf)
        .build()
        .expect("reader participant");
    let qos = QosPolicyBuilder::new()
        .reliability(Reliability::Reliable { max_blocking_time: rustdds::Duration::from_secs(1) })
        .history(History::KeepLast { depth: 10 })
        .build();
    let tw = dp_w.create_topic("blob".into(), "Blob".into(), &qos, TopicKind::NoKey).expect("topic");
    let tr = dp_r.create_topic("blob".into(), "Blob".into(), &qos, TopicKind::NoKey).expect("topic");
    let writer = dp_w.create_publisher(&qos).unwrap().create_datawriter_no_key_cdr::<Blob>(&tw, None).expect("writer");
    let mut reader =
        dp_r.create_subscriber(&qos).unwrap().create_datareader_no_key_cdr::<Blob>(&tr, None).expect("reader");
    // Matched both ways once a probe gets through.
    let t0 = Instant::now();
    loop {
        assert!(t0.elapsed() < Duration::from_secs(20), "no match within 20 s");
        writer.write(Blob { seq: u32::MAX, data: Vec::new() }, None).expect("write probe");
        std::thread::sleep(Duration::from_millis(50));
        if matches!(reader.take_next_sample(), Ok(Some(_))) {
            break;
        }
    }
    while let Ok(Some(_)) = reader.take_next_sample() {}
    for (seq, &size) in sizes.iter().enumerate() {
        let seq = seq as u32;
        let sent = Instant::now();
        let big = Blob { seq, data: vec![(seq % 251) as u8; size] };
        if with_rsi {
            let rsi = rustdds::SampleIdentity {
                writer_guid: rustdds::GUID::GUID_UNKNOWN,
                sequence_number: rustdds::SequenceNumber::new(i64::from(seq) + 1),
            };
            writer
                .write_with_options(big, rustdds::WriteOptionsBuilder::new().related_sample_identity(rsi).build())
                .expect("write");
        } else {
            writer.write(big, None).expect("write");
        }
        // A small sample right behind it: it cannot be delivered before the big one.
        writer.write(Blob { seq: 1000 + seq, data: vec![1; 10] }, None).expect("write");
        let mut got = Vec::new();
        while !(got.contains(&seq) && got.contains(&(1000 + seq))) && sent.elapsed() < Duration::from_secs(120) {
            match reader.take_next_sample() {
                Ok(Some(s)) => {
                    let b = s.into_value();
                    println!("  sample seq {} ({} bytes) after {:?}", b.seq, b.data.len(), sent.elapsed());
                    got.push(b.seq);
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(1)),
                Err(e) => panic!("read error: {e:?}"),
            }
        }
        let both = got.contains(&seq) && got.contains(&(1000 + seq));
        println!(
            "{size} bytes ({} fragments of 256 bytes), reader SO_RCVBUF {rcvbuf}, related_sample_identity {with_rsi}: {} within {:?}",
            size.div_ceil(256),
            if both { "both samples" } else { "NOT both samples" },
            sent.elapsed()
        );
    }
}
