//! `recording.mcap` for Foxglove: topic `/plate` carries the plate as a
//! `foxglove.SceneUpdate` with one `TriangleListPrimitive` per frame, topic `/swimmer` the
//! scalar columns of the time series (JSON, with a JSON schema), both at each output
//! interval. Log time is simulation time, one stroke period = 1 s, so files are
//! reproducible and Foxglove's time axis reads in periods.

use super::Recorder;
use crate::swimmer::COLUMNS;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// The subset of Foxglove's `SceneUpdate` JSON schema this file uses.
const SCENE_UPDATE_SCHEMA: &str = r##"{
  "title": "foxglove.SceneUpdate",
  "type": "object",
  "properties": {
    "deletions": {"type": "array", "items": {"type": "object"}},
    "entities": {"type": "array", "items": {"type": "object", "properties": {
      "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
      "frame_id": {"type": "string"},
      "id": {"type": "string"},
      "lifetime": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
      "frame_locked": {"type": "boolean"},
      "triangles": {"type": "array", "items": {"type": "object", "properties": {
        "pose": {"type": "object"},
        "points": {"type": "array", "items": {"type": "object", "properties": {
          "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}}},
        "color": {"type": "object", "properties": {
          "r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}},
        "colors": {"type": "array"},
        "indices": {"type": "array", "items": {"type": "integer"}}
      }}}
    }}}
  }
}"##;

/// Log time in ns of `step`: one stroke period (`period` steps) is one second.
pub fn log_time(step: u64, period: f64) -> u64 {
    (step as f64 / period * 1e9).round() as u64
}

fn timestamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn scene(rec: &Recorder, positions: &[f64], ns: u64) -> Value {
    // A TriangleListPrimitive lists each triangle's three points in order.
    let points: Vec<Value> = rec
        .triangles
        .iter()
        .flat_map(|t| t.iter())
        .map(|&i| {
            let p = &positions[3 * i as usize..3 * i as usize + 3];
            json!({"x": p[0], "y": p[1], "z": p[2]})
        })
        .collect();
    json!({
        "deletions": [],
        "entities": [{
            "timestamp": timestamp(ns),
            "frame_id": "world",
            "id": "plate",
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": false,
            "metadata": [],
            "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
            "texts": [], "models": [],
            "triangles": [{
                "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
                         "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                "points": points,
                "color": {"r": 0.2, "g": 0.5, "b": 0.9, "a": 0.9},
                "colors": [],
                "indices": []
            }]
        }]
    })
}

fn scalar_schema() -> String {
    let props: serde_json::Map<String, Value> = std::iter::once("step")
        .chain(COLUMNS)
        .map(|c| (c.to_string(), json!({"type": "number"})))
        .collect();
    json!({"title": "flexswim.Sample", "type": "object", "properties": props}).to_string()
}

/// Writes the recording of `rec` to `path`.
pub fn write(path: &Path, rec: &Recorder) -> Result<(), ::mcap::McapError> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut w = ::mcap::WriteOptions::new()
        .library("flexswim-coordinator")
        .create(file)?;
    let scene_schema = w.add_schema(
        "foxglove.SceneUpdate",
        "jsonschema",
        SCENE_UPDATE_SCHEMA.as_bytes(),
    )?;
    let sample_schema =
        w.add_schema("flexswim.Sample", "jsonschema", scalar_schema().as_bytes())?;
    let none = BTreeMap::new();
    let plate = w.add_channel(scene_schema, "/plate", "json", &none)?;
    let swimmer = w.add_channel(sample_schema, "/swimmer", "json", &none)?;
    let mut seq = 0u32;
    let mut put = |w: &mut ::mcap::Writer<_>, channel_id, ns, data: &[u8]| {
        seq += 1;
        w.write_to_known_channel(
            &::mcap::records::MessageHeader {
                channel_id,
                sequence: seq,
                log_time: ns,
                publish_time: ns,
            },
            data,
        )
    };
    let mut rows = rec.rows.iter().peekable();
    for frame in &rec.frames {
        let ns = log_time(frame.step, rec.period);
        put(
            &mut w,
            plate,
            ns,
            scene(rec, &frame.positions, ns).to_string().as_bytes(),
        )?;
        while let Some(row) = rows.next_if(|r| r.step <= frame.step) {
            if row.step == frame.step {
                let mut obj = serde_json::Map::new();
                obj.insert("step".into(), json!(row.step));
                for (c, v) in COLUMNS.iter().zip(row.values) {
                    obj.insert(c.to_string(), json!(v));
                }
                put(
                    &mut w,
                    swimmer,
                    ns,
                    Value::Object(obj).to_string().as_bytes(),
                )?;
            }
        }
    }
    w.finish()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::swimmer::Row;
    use shared::slave::SurfaceMesh;

    /// The file reads back with the mcap reader: two channels with their schemas, one scene
    /// per frame and one sample per frame after the initial one, at simulation log times.
    #[test]
    fn recording_reads_back() {
        let mesh = SurfaceMesh {
            triangles: vec![[0, 1, 2], [1, 3, 2]],
            initial: (0..24).map(|i| i as f64).collect(),
        };
        let mut rec = Recorder::new(&mesh, 40.0, 5);
        for step in 1..=20u64 {
            rec.rows.push(Row {
                step,
                values: [step as f64; crate::swimmer::NCOL],
            });
            if step % 5 == 0 {
                rec.frames.push(crate::record::Frame {
                    step,
                    positions: vec![0.5; 12],
                });
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.mcap");
        write(&path, &rec).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let mut scenes = 0;
        let mut samples = 0;
        for m in ::mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            let value: Value = serde_json::from_slice(&m.data).unwrap();
            match m.channel.topic.as_str() {
                "/plate" => {
                    scenes += 1;
                    let schema = m.channel.schema.as_ref().unwrap();
                    assert_eq!(schema.name, "foxglove.SceneUpdate");
                    let points = &value["entities"][0]["triangles"][0]["points"];
                    assert_eq!(points.as_array().unwrap().len(), 6, "3 points per triangle");
                }
                "/swimmer" => {
                    samples += 1;
                    let step = value["step"].as_u64().unwrap();
                    assert_eq!(m.log_time, log_time(step, 40.0));
                    assert_eq!(value["te_z"].as_f64().unwrap(), step as f64);
                }
                other => panic!("unexpected topic {other}"),
            }
        }
        assert_eq!((scenes, samples), (5, 4));
        assert_eq!(
            log_time(40, 40.0),
            1_000_000_000,
            "one period is one second"
        );
    }
}
