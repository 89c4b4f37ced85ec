//! Writes bags with [`BagWriter`] and reads them back with the `mcap` crate (summary,
//! schemas, channels, statistics) and with [`read_bag`], also after a simulated kill.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vantage_bag::metadata::BagMetadata;
use vantage_bag::msgdef;
use vantage_bag::qos::{Durability, History, QosProfile, Reliability, parse_offered_qos};
use vantage_bag::reader::read_bag;
use vantage_bag::writer::{BagWriter, OutMessage, TopicSpec, WriterOptions};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vantage_bag_test_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn specs() -> Vec<TopicSpec> {
    vec![
        TopicSpec {
            name: "/grasp_result".into(),
            type_name: "vantage_msgs/msg/GraspResult".into(),
            offered_qos: vec![QosProfile::new(
                History::Unknown,
                0,
                Reliability::Reliable,
                Durability::TransientLocal,
            )],
        },
        TopicSpec {
            name: "/tf".into(),
            type_name: "tf2_msgs/msg/TFMessage".into(),
            offered_qos: vec![],
        },
        TopicSpec {
            name: "/tf_static".into(),
            type_name: "tf2_msgs/msg/TFMessage".into(),
            offered_qos: vec![],
        },
    ]
}

/// Random payloads with a CDR header, random topics, increasing times.
fn messages(rng: &mut ChaCha8Rng, n: usize) -> Vec<(usize, u64, Vec<u8>)> {
    let mut t = 1_700_000_000_000_000_000u64;
    (0..n)
        .map(|_| {
            t += rng.random_range(1..1_000_000);
            let len = rng.random_range(0..2000);
            let mut data = vec![0, 1, 0, 0];
            data.extend((0..len).map(|_| rng.random::<u8>()));
            (rng.random_range(0..3), t, data)
        })
        .collect()
}

#[test]
fn bag_reads_back_with_the_mcap_crate() {
    let seed = 7;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dir = tmp("full");
    let opts = WriterOptions {
        chunk_size: 16 * 1024,
        flush_interval: Duration::from_secs(3600),
    };
    let mut bag = BagWriter::create(&dir, opts).unwrap();
    let ids: Vec<_> = specs().iter().map(|s| bag.add_topic(s).unwrap()).collect();
    let msgs = messages(&mut rng, 200);
    for (i, (topic, t, data)) in msgs.iter().enumerate() {
        let m = OutMessage {
            log_time: *t,
            publish_time: t - 10,
            sequence: i as u32,
            data,
        };
        bag.write(ids[*topic], &m).unwrap();
    }
    let meta = bag.finish().unwrap();

    // metadata.yaml on disk equals the returned metadata and counts every message.
    let on_disk = BagMetadata::load(&dir).unwrap();
    assert_eq!(on_disk, meta);
    assert_eq!(meta.version, 9);
    assert_eq!(meta.storage_identifier, "mcap");
    assert_eq!(meta.ros_distro, "jazzy");
    assert_eq!(meta.message_count, 200, "seed {seed}");
    assert_eq!(meta.starting_time.nanoseconds_since_epoch, msgs[0].1);
    assert_eq!(meta.duration.nanoseconds, msgs[199].1 - msgs[0].1);
    for (k, info) in meta.topics_with_message_count.iter().enumerate() {
        let want = msgs.iter().filter(|m| m.0 == k).count() as u64;
        assert_eq!(info.message_count, want, "topic {k}, seed {seed}");
        assert_eq!(info.topic_metadata.serialization_format, "cdr");
    }
    let qos = &meta.topics_with_message_count[0].topic_metadata;
    assert_eq!(
        parse_offered_qos(&qos.offered_qos_profiles).unwrap(),
        specs()[0].offered_qos
    );
    assert!(qos.type_description_hash.starts_with("RIHS01_"));

    // The mcap crate: summary with statistics, schemas and channels as rosbag2 writes.
    let file = dir.join(&meta.relative_file_paths[0]);
    assert_eq!(
        meta.relative_file_paths[0],
        format!("{}_0.mcap", dir.file_name().unwrap().to_str().unwrap())
    );
    let bytes = std::fs::read(&file).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let stats = summary.stats.as_ref().expect("statistics");
    assert_eq!(stats.message_count, 200);
    assert_eq!(stats.schema_count, 2, "one schema per type");
    assert_eq!(stats.channel_count, 3);
    assert!(
        summary.chunk_indexes.len() > 5,
        "{} chunks",
        summary.chunk_indexes.len()
    );
    for ch in summary.channels.values() {
        let schema = ch.schema.as_ref().unwrap();
        assert_eq!(ch.message_encoding, "cdr");
        assert_eq!(schema.encoding, "ros2msg");
        let spec = specs().into_iter().find(|s| s.name == ch.topic).unwrap();
        assert_eq!(schema.name, spec.type_name);
        assert_eq!(
            std::str::from_utf8(&schema.data).unwrap(),
            msgdef::full_definition(&spec.type_name).unwrap()
        );
        assert!(ch.metadata.contains_key("offered_qos_profiles"));
        assert!(ch.metadata.contains_key("topic_type_hash"));
    }
    let records: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .collect();
    assert_eq!(records.len(), 200);
    for (r, (topic, t, data)) in records.iter().zip(&msgs) {
        assert_eq!(r.channel.topic, specs()[*topic].name);
        assert_eq!(r.log_time, *t);
        assert_eq!(r.publish_time, t - 10);
        assert_eq!(&r.data[..], &data[..]);
    }
    // The rosbag2 metadata record.
    let md = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "rosbag2")
        .expect("rosbag2 record");
    let rec = mcap::read::metadata(&bytes, md).unwrap();
    assert!(rec.metadata["serialized_metadata"].contains("storage_identifier: mcap"));

    // Our reader agrees.
    let back = read_bag(&dir).unwrap();
    assert!(back.truncated.is_none());
    assert_eq!(back.messages.len(), 200);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn killed_writer_leaves_the_flushed_chunks_readable() {
    let seed = 11;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dir = tmp("killed");
    let opts = WriterOptions {
        chunk_size: u64::MAX,
        flush_interval: Duration::ZERO,
    };
    let mut bag = BagWriter::create(&dir, opts).unwrap();
    let ids: Vec<_> = specs().iter().map(|s| bag.add_topic(s).unwrap()).collect();
    let msgs = messages(&mut rng, 60);
    let flushed = rng.random_range(10..50);
    for (i, (topic, t, data)) in msgs.iter().enumerate() {
        let m = OutMessage {
            log_time: *t,
            publish_time: *t,
            sequence: i as u32,
            data,
        };
        bag.write(ids[*topic], &m).unwrap();
        if i + 1 == flushed {
            assert!(bag.tick(Instant::now()).unwrap(), "zero interval flushes");
        }
    }
    // "Kill": drop without finish, after the writer buffered a partial chunk. The mcap
    // crate's Drop would finish the file, so leak it like a SIGKILL would.
    std::mem::forget(bag);
    let meta = BagMetadata::load(&dir).unwrap();
    assert_eq!(meta.message_count, flushed as u64, "seed {seed}");
    let back = read_bag(&dir).unwrap();
    assert!(back.truncated.is_some(), "no footer after a kill");
    assert_eq!(back.messages.len(), flushed, "seed {seed}");
    for (m, (_, t, data)) in back.messages.iter().zip(&msgs) {
        assert_eq!(m.log_time, *t);
        assert_eq!(m.data, *data);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn creating_over_a_non_empty_folder_or_bad_topics_fails() {
    let dir = tmp("nonempty");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("x"), "x").unwrap();
    assert!(BagWriter::create(&dir, WriterOptions::default()).is_err());
    std::fs::remove_dir_all(&dir).unwrap();

    let dir = tmp("badtopic");
    let mut bag = BagWriter::create(&dir, WriterOptions::default()).unwrap();
    let spec = &specs()[1];
    bag.add_topic(spec).unwrap();
    assert!(bag.add_topic(spec).is_err(), "duplicate topic");
    let unknown = TopicSpec {
        name: "/x".into(),
        type_name: "foo_msgs/msg/Bar".into(),
        offered_qos: vec![],
    };
    assert!(bag.add_topic(&unknown).is_err());
    bag.finish().unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}
