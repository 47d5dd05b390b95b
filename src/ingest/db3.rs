//! Reader of one rosbag2 SQLite (`.db3`) storage file (part of the ingest source).
//!
//! Older ROS 2 recorders store `topics(id, name, type, serialization_format, ...)` and
//! `messages(id, topic_id, timestamp, data)`. Rows of the input topics are fetched in pages
//! ordered by `(timestamp, id)` (keyset paging, which rosbag2's `timestamp_idx` index serves),
//! so memory stays at one page and the order is exact. `timestamp` is the receive time in ns;
//! db3 has no publish time, so the header stamp stands in for it.

use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};

use rusqlite::{Connection, OpenFlags};

use super::{
    check_channel, missing_split, one_line, Ctx, Frame, IngestError, Kind, Place, Received, Result,
    Secs,
};

/// Rows fetched per query.
const PAGE: i64 = 2048;

struct Row {
    id: i64,
    topic_id: i64,
    timestamp: i64,
    data: Vec<u8>,
}

pub(crate) struct Db3File {
    path: PathBuf,
    conn: Connection,
    /// Input topics by `topics.id`.
    inputs: HashMap<i64, (Kind, String)>,
    /// `IN (...)` list of the input topic ids.
    id_list: String,
    page: VecDeque<Row>,
    /// Last (timestamp, id) fetched.
    cursor: (i64, i64),
    exhausted: bool,
    errors: VecDeque<IngestError>,
    size: u64,
    rows_total: u64,
    rows_done: u64,
}

impl Db3File {
    pub(crate) fn open(path: &Path, ctx: &mut Ctx) -> Result<Db3File> {
        if !path.exists() {
            return Err(missing_split(path));
        }
        let sql_err = |e: rusqlite::Error| IngestError::Sqlite {
            path: path.to_path_buf(),
            detail: one_line(&e.to_string()),
        };
        let conn = Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(sql_err)?;
        let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        let mut topics = Vec::new();
        {
            let mut stmt = conn
                .prepare("SELECT id, name, type, serialization_format FROM topics")
                .map_err(|e| IngestError::Sqlite {
                    path: path.to_path_buf(),
                    detail: one_line(&format!("{e} (expected a rosbag2 topics table)")),
                })?;
            let rows = stmt
                .query_map([], |r| {
                    Ok((
                        r.get::<_, i64>(0)?,
                        r.get::<_, String>(1)?,
                        r.get::<_, String>(2)?,
                        r.get::<_, String>(3)?,
                    ))
                })
                .map_err(sql_err)?;
            for row in rows {
                topics.push(row.map_err(sql_err)?);
            }
        }
        let mut errors = VecDeque::new();
        let mut inputs = HashMap::new();
        for (id, name, type_name, format) in topics {
            match ctx.kind_of(&name) {
                None => ctx.unknown_topic(path, &name, &type_name),
                Some(kind) => {
                    match check_channel(path, &name, kind, Some(&type_name), None, &format) {
                        None => {
                            inputs.insert(id, (kind, name));
                        }
                        Some(e) => errors.push_back(e),
                    }
                }
            }
        }
        let mut ids: Vec<i64> = inputs.keys().copied().collect();
        ids.sort_unstable();
        let id_list = ids
            .iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(",");
        let rows_total = if ids.is_empty() {
            0
        } else {
            conn.query_row(
                &format!("SELECT COUNT(*) FROM messages WHERE topic_id IN ({id_list})"),
                [],
                |r| r.get::<_, i64>(0),
            )
            .map_err(|e| IngestError::Sqlite {
                path: path.to_path_buf(),
                detail: one_line(&format!("{e} (expected a rosbag2 messages table)")),
            })? as u64
        };
        Ok(Db3File {
            path: path.to_path_buf(),
            conn,
            exhausted: ids.is_empty(),
            inputs,
            id_list,
            page: VecDeque::new(),
            cursor: (i64::MIN, i64::MIN),
            errors,
            size,
            rows_total,
            rows_done: 0,
        })
    }

    pub(crate) fn bytes_done(&self) -> u64 {
        if self.rows_total == 0 {
            return if self.exhausted { self.size } else { 0 };
        }
        (self.size as u128 * self.rows_done as u128 / self.rows_total as u128) as u64
    }

    fn fetch(&mut self) -> Result<()> {
        let sql = format!(
            "SELECT id, topic_id, timestamp, data FROM messages \
             WHERE topic_id IN ({}) AND timestamp >= ?1 AND (timestamp > ?1 OR id > ?2) \
             ORDER BY timestamp, id LIMIT {PAGE}",
            self.id_list
        );
        let (ts, id) = self.cursor;
        let path = &self.path;
        let sql_err = |e: rusqlite::Error| IngestError::Sqlite {
            path: path.clone(),
            detail: one_line(&format!("{e} (after messages row timestamp {ts}, id {id})")),
        };
        let mut stmt = self.conn.prepare_cached(&sql).map_err(sql_err)?;
        let rows = stmt
            .query_map([ts, id], |r| {
                Ok(Row {
                    id: r.get(0)?,
                    topic_id: r.get(1)?,
                    timestamp: r.get(2)?,
                    data: r.get(3)?,
                })
            })
            .map_err(sql_err)?;
        let mut n = 0;
        let mut last = self.cursor;
        for row in rows {
            let row = row.map_err(sql_err)?;
            last = (row.timestamp, row.id);
            self.page.push_back(row);
            n += 1;
        }
        drop(stmt);
        self.cursor = last;
        if n < PAGE {
            self.exhausted = true;
        }
        Ok(())
    }

    pub(crate) fn next_item(&mut self, _ctx: &mut Ctx) -> Option<Result<Received>> {
        if let Some(e) = self.errors.pop_front() {
            return Some(Err(e));
        }
        loop {
            if self.page.is_empty() {
                if self.exhausted {
                    return None;
                }
                if let Err(e) = self.fetch() {
                    self.exhausted = true;
                    return Some(Err(e));
                }
                continue;
            }
            let row = self.page.pop_front()?;
            self.rows_done += 1;
            let Some((kind, topic)) = self.inputs.get(&row.topic_id) else {
                continue;
            };
            let log_time = row.timestamp.max(0) as u64;
            return Some(match kind.decode(&row.data) {
                Ok(frame) => {
                    let stamp = match &frame {
                        Frame::Accel(m) => m.header.stamp.as_nanos(),
                        Frame::Position(m) => m.header.stamp.as_nanos(),
                    };
                    Ok(Received {
                        log_time_ns: log_time,
                        publish_time_ns: stamp,
                        topic: topic.clone(),
                        frame,
                        raw: row.data,
                    })
                }
                Err(source) => Err(IngestError::Cdr {
                    path: self.path.clone(),
                    place: Place::Row { id: row.id },
                    topic: topic.clone(),
                    log_time: Secs(log_time),
                    type_name: kind.type_name(),
                    source,
                }),
            });
        }
    }
}
