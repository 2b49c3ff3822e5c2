//! Reuse of prepared stages by content: a reload whose pictures did not change takes their
//! matte, correspondences and fits from the last preparation instead of computing them
//! again on the player's cores.
//!
//! Each expensive stage (a matte, a clean plate, a character's pose pair, a prop's grid, a
//! component's fit, the phase fit) asks [`Reuse::get_or_try`] with a [`Key`] that holds
//! *everything* the stage reads: the decoded pixels of its pictures and every setting that
//! feeds it (written out in full, not hashed), so an entry is only ever returned for inputs
//! equal byte for byte to the ones it was made from. A changed pixel cannot hit a stale
//! entry, and a hit is the very value a fresh preparation computes (stages are pure
//! functions of their key).
//!
//! Memory is bounded by generations: an entry lives while the current or the previous
//! successful preparation used it ([`Reuse::begin`], [`Reuse::finish`]); everything else,
//! including what a rejected reload made, is dropped when a preparation finishes.

use std::any::Any;
use std::collections::HashMap;
use std::fmt::Debug;

use crate::raster::Pixmap;

/// The full input of one stage: its name and every byte it reads, in order.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Key(Vec<u8>);

impl Key {
    /// A key for `stage` (a stage's name keeps two stages with equal inputs apart).
    pub fn new(stage: &str) -> Self {
        let mut key = Key(Vec::new());
        key.bytes(stage.as_bytes());
        key
    }

    /// Adds raw bytes, prefixed by their length so that boundaries count.
    pub fn bytes(&mut self, bytes: &[u8]) -> &mut Self {
        self.0
            .extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        self.0.extend_from_slice(bytes);
        self
    }

    /// Adds a picture: its size and its premultiplied pixels.
    pub fn picture(&mut self, picture: &Pixmap) -> &mut Self {
        self.bytes(&picture.width().to_le_bytes());
        self.bytes(&picture.height().to_le_bytes());
        self.bytes(picture.data())
    }

    /// Adds a setting by its `Debug` text, which spells out every field (floats in their
    /// shortest exact form, so two different values never print alike).
    pub fn debug(&mut self, value: &impl Debug) -> &mut Self {
        self.bytes(format!("{value:?}").as_bytes())
    }
}

struct Entry {
    value: Box<dyn Any + Send>,
    /// The preparation that last asked for it.
    used_in: u64,
    /// The last successful preparation that used it.
    kept_by: Option<u64>,
}

/// Prepared stages by content, for one loader (the watcher's); see the module docs.
pub struct Reuse {
    enabled: bool,
    entries: HashMap<Key, Entry>,
    /// The preparation under way (or the last one).
    generation: u64,
    /// The last successful preparation before the current one.
    previous: Option<u64>,
    counts: ReuseCounts,
}

/// Hits and misses of the preparation under way (or the last one).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReuseCounts {
    /// Stages taken from an earlier preparation.
    pub hits: usize,
    /// Stages computed.
    pub misses: usize,
}

impl Debug for Reuse {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reuse")
            .field("enabled", &self.enabled)
            .field("entries", &self.entries.len())
            .field("generation", &self.generation)
            .finish()
    }
}

impl Default for Reuse {
    fn default() -> Self {
        Reuse::new()
    }
}

impl Reuse {
    /// An empty cache that keeps what it is given.
    pub fn new() -> Self {
        Reuse {
            enabled: true,
            entries: HashMap::new(),
            generation: 0,
            previous: None,
            counts: ReuseCounts::default(),
        }
    }

    /// A cache that keeps nothing: every stage is computed (a one-off preparation, or a
    /// player asked not to reuse).
    pub fn off() -> Self {
        Reuse {
            enabled: false,
            ..Reuse::new()
        }
    }

    /// Whether it keeps anything.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Starts a preparation.
    pub fn begin(&mut self) {
        self.generation += 1;
        self.counts = ReuseCounts::default();
    }

    /// The value of the stage `key` names: the one kept from an earlier preparation, or
    /// `make`'s (kept when it succeeds). Errors are never kept.
    pub fn get_or_try<T, E>(
        &mut self,
        key: Key,
        make: impl FnOnce() -> Result<T, E>,
    ) -> Result<T, E>
    where
        T: Clone + Send + 'static,
    {
        if !self.enabled {
            self.counts.misses += 1;
            return make();
        }
        if let Some(entry) = self.entries.get_mut(&key)
            && let Some(value) = entry.value.downcast_ref::<T>()
        {
            entry.used_in = self.generation;
            self.counts.hits += 1;
            return Ok(value.clone());
        }
        self.counts.misses += 1;
        let value = make()?;
        self.insert(key, value.clone());
        Ok(value)
    }

    /// Keeps `value` for `key` (a stage's result known by other means, such as a model
    /// file that records the same inputs).
    pub fn insert<T: Send + 'static>(&mut self, key: Key, value: T) {
        if !self.enabled {
            return;
        }
        self.entries.insert(
            key,
            Entry {
                value: Box::new(value),
                used_in: self.generation,
                kept_by: None,
            },
        );
    }

    /// Ends the preparation begun last. When it `succeeded` (its content plays now), what
    /// it used is kept with what the previous successful one used, and the rest dropped;
    /// when it failed, what only it made is dropped.
    pub fn finish(&mut self, succeeded: bool) {
        let generation = self.generation;
        if succeeded {
            let previous = self.previous.replace(generation);
            for entry in self.entries.values_mut() {
                if entry.used_in == generation {
                    entry.kept_by = Some(generation);
                }
            }
            self.entries
                .retain(|_, e| e.kept_by.is_some_and(|k| Some(k) >= previous));
        } else {
            self.entries.retain(|_, e| e.kept_by.is_some());
        }
    }

    /// Hits and misses since [`Reuse::begin`].
    pub fn counts(&self) -> ReuseCounts {
        self.counts
    }

    /// How many stage results are kept.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether nothing is kept.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(text: &str) -> Key {
        let mut k = Key::new("test");
        k.bytes(text.as_bytes());
        k
    }

    /// Prepares the stages `names` in one preparation, counting how many were computed.
    fn prepare(reuse: &mut Reuse, names: &[&str], succeeded: bool) -> usize {
        reuse.begin();
        let mut computed = 0;
        for name in names {
            let value: Result<String, ()> = reuse.get_or_try(key(name), || {
                computed += 1;
                Ok(name.to_uppercase())
            });
            assert_eq!(value.unwrap(), name.to_uppercase());
        }
        reuse.finish(succeeded);
        computed
    }

    #[test]
    fn keeps_what_the_current_and_previous_preparations_used() {
        let mut reuse = Reuse::new();
        assert_eq!(prepare(&mut reuse, &["a", "b"], true), 2);
        assert_eq!(prepare(&mut reuse, &["a", "c"], true), 1, "a is reused");
        assert_eq!(reuse.len(), 3, "b stays: the previous preparation used it");
        assert_eq!(prepare(&mut reuse, &["a", "d"], true), 1);
        assert_eq!(reuse.len(), 3, "b is gone: a, c and d are left");
        assert_eq!(prepare(&mut reuse, &["b"], true), 1, "b was dropped");
        // A failed preparation keeps nothing new and drops nothing old.
        assert_eq!(prepare(&mut reuse, &["e", "a"], false), 1);
        assert_eq!(reuse.len(), 3, "a, d and b");
        assert_eq!(prepare(&mut reuse, &["e"], true), 1, "e was not kept");
    }

    #[test]
    fn keys_differ_by_any_byte_and_by_their_boundaries() {
        let mut reuse = Reuse::new();
        reuse.begin();
        let mut a = Key::new("stage");
        a.bytes(b"ab").bytes(b"c");
        let mut b = Key::new("stage");
        b.bytes(b"a").bytes(b"bc");
        assert_ne!(a, b);
        let one: Result<u32, ()> = reuse.get_or_try(a.clone(), || Ok(1));
        let two: Result<u32, ()> = reuse.get_or_try(b, || Ok(2));
        assert_eq!((one, two), (Ok(1), Ok(2)));
        let again: Result<u32, ()> = reuse.get_or_try(a, || Ok(3));
        assert_eq!(again, Ok(1));
        let mut p = Pixmap::new(2, 2);
        let before = Key::new("picture").picture(&p).clone();
        p.data_mut()[5] = 1;
        assert_ne!(before, Key::new("picture").picture(&p).clone());
    }

    #[test]
    fn errors_are_not_kept_and_off_keeps_nothing() {
        let mut reuse = Reuse::new();
        reuse.begin();
        let failed: Result<u32, &str> = reuse.get_or_try(key("x"), || Err("no"));
        assert!(failed.is_err());
        let ok: Result<u32, &str> = reuse.get_or_try(key("x"), || Ok(7));
        assert_eq!(ok, Ok(7));
        assert_eq!(reuse.counts(), ReuseCounts { hits: 0, misses: 2 });
        let mut off = Reuse::off();
        assert_eq!(prepare(&mut off, &["a"], true), 1);
        assert_eq!(prepare(&mut off, &["a"], true), 1);
        assert!(off.is_empty());
    }
}
