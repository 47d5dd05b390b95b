//! The PostgreSQL engine of the store (a fleet: many trains writing into one maintenance
//! database), over the synchronous `postgres` client. Statements are the store's with `?N`
//! placeholders written as `$N`; transactions are READ COMMITTED, and a unique-key race or a
//! serialisation failure is retried by the store. Adapter only.

use super::store::{Db, Engine, Val};
use postgres::types::{ToSql, Type};
use postgres::{Client, NoTls};

pub struct PgDb {
    client: Client,
}

impl PgDb {
    pub fn connect(url: &str) -> Result<PgDb, String> {
        let client = Client::connect(url, NoTls).map_err(|e| describe(&e))?;
        Ok(PgDb { client })
    }
}

/// The server's message where there is one (the client's Display says only "db error").
fn describe(e: &postgres::Error) -> String {
    match e.as_db_error() {
        Some(d) => format!("{}: {} ({})", d.severity(), d.message(), d.code().code()),
        None => e.to_string(),
    }
}

/// `?N` -> `$N` (the store writes no `?` inside literals).
fn pg_sql(sql: &str) -> String {
    sql.replace('?', "$")
}

fn bind(params: &[Val]) -> Vec<Box<dyn ToSql + Sync>> {
    params
        .iter()
        .map(|v| -> Box<dyn ToSql + Sync> {
            match v {
                Val::Null => Box::new(Option::<String>::None),
                Val::Int(i) => Box::new(*i),
                Val::Real(f) => Box::new(*f),
                Val::Text(s) => Box::new(s.clone()),
            }
        })
        .collect()
}

/// Binds with the statement's own parameter types (a NULL or an integer given for a
/// DOUBLE PRECISION column).
fn bind_typed(params: &[Val], types: &[Type]) -> Vec<Box<dyn ToSql + Sync>> {
    let mut out = bind(params);
    for (i, t) in types.iter().enumerate() {
        let Some(v) = params.get(i) else { break };
        out[i] = match (v, t) {
            (Val::Null, &Type::INT8) => Box::new(Option::<i64>::None),
            (Val::Null, &Type::FLOAT8) => Box::new(Option::<f64>::None),
            (Val::Int(i), &Type::FLOAT8) => Box::new(*i as f64),
            (Val::Real(f), &Type::INT8) => Box::new(*f as i64),
            (Val::Int(i), &Type::INT4) => Box::new(*i as i32),
            (Val::Int(i), &Type::TEXT) => Box::new(i.to_string()),
            _ => continue,
        };
    }
    out
}

impl PgDb {
    fn run(
        &mut self,
        sql: &str,
        params: &[Val],
    ) -> Result<(postgres::Statement, Vec<Box<dyn ToSql + Sync>>), String> {
        let st = self
            .client
            .prepare(&pg_sql(sql))
            .map_err(|e| describe(&e))?;
        let b = bind_typed(params, st.params());
        Ok((st, b))
    }
}

impl Db for PgDb {
    fn engine(&self) -> Engine {
        Engine::Postgres
    }

    fn exec(&mut self, sql: &str, params: &[Val]) -> Result<u64, String> {
        let (st, b) = self.run(sql, params)?;
        let refs: Vec<&(dyn ToSql + Sync)> = b.iter().map(|x| x.as_ref()).collect();
        self.client.execute(&st, &refs).map_err(|e| describe(&e))
    }

    fn query(&mut self, sql: &str, params: &[Val]) -> Result<Vec<Vec<Val>>, String> {
        let (st, b) = self.run(sql, params)?;
        let refs: Vec<&(dyn ToSql + Sync)> = b.iter().map(|x| x.as_ref()).collect();
        let rows = self.client.query(&st, &refs).map_err(|e| describe(&e))?;
        let mut out = Vec::with_capacity(rows.len());
        for r in rows {
            let mut row = Vec::with_capacity(r.len());
            for (i, c) in r.columns().iter().enumerate() {
                let t = c.type_();
                let v = if *t == Type::INT8 {
                    r.try_get::<_, Option<i64>>(i).map(|o| o.map(Val::Int))
                } else if *t == Type::INT4 {
                    r.try_get::<_, Option<i32>>(i)
                        .map(|o| o.map(|x| Val::Int(x as i64)))
                } else if *t == Type::FLOAT8 {
                    r.try_get::<_, Option<f64>>(i).map(|o| o.map(Val::Real))
                } else if *t == Type::NUMERIC {
                    // Not produced by the store's statements.
                    Ok(None)
                } else {
                    r.try_get::<_, Option<String>>(i).map(|o| o.map(Val::Text))
                };
                row.push(v.map_err(|e| e.to_string())?.unwrap_or(Val::Null));
            }
            out.push(row);
        }
        Ok(out)
    }

    fn batch(&mut self, sql: &str) -> Result<(), String> {
        self.client.batch_execute(sql).map_err(|e| describe(&e))
    }

    fn begin(&mut self) -> Result<(), String> {
        self.client.batch_execute("BEGIN").map_err(|e| describe(&e))
    }

    fn is_conflict(&self, message: &str) -> bool {
        // unique_violation, serialization_failure, deadlock_detected
        message.contains("(23505)") || message.contains("(40001)") || message.contains("(40P01)")
    }
}
