-- What each camera's pipeline runs (api/camera.hpp, CameraOptions), as JSON text. Cameras made
-- before this migration take the defaults.
ALTER TABLE cameras ADD COLUMN options TEXT NOT NULL DEFAULT '{"model":"ours","shadow":"both","grey":false}';
