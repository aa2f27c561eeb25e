find_package(SQLite3 REQUIRED)           # SQLite::SQLite3 (Debian: libsqlite3-dev)
