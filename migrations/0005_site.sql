-- The site (api/site.hpp): one row, its areas as JSON text ([{"name", "outline": [[x, y], ...]}]),
-- and the floor plan's placement (JSON text) and PNG image when it has one.
CREATE TABLE site (
  id INTEGER PRIMARY KEY CHECK (id = 1),
  areas TEXT NOT NULL DEFAULT '[]',
  plan TEXT,
  plan_png BLOB,
  updated_at_ms INTEGER NOT NULL
);
