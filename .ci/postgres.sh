# Sourced by .ci/run: install Debian's PostgreSQL when missing, start a throw-away server on the
# loopback interface, export KINVERIFY_TEST_POSTGRES for the store's tests, stop it on exit.
# Any failure only says so: the PostgreSQL tests then skip, with the reason.
kv_pg_start() {
  local bin port dir as=()
  if ! ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; then
    if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
      (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql) \
        >/tmp/kinverify-ci-apt-pg.log 2>&1 || { echo "ci: PostgreSQL could not be installed (see /tmp/kinverify-ci-apt-pg.log)"; return 0; }
    else
      echo "ci: no PostgreSQL and no apt-get as root to install it"; return 0
    fi
  fi
  bin=$(ls -d /usr/lib/postgresql/*/bin | sort -V | tail -1)
  dir=$(mktemp -d /tmp/kinverify-ci-pg.XXXXXX)
  if [ "$(id -u)" = 0 ]; then chown postgres "$dir"; as=(runuser -u postgres --); fi
  chmod 755 "$dir"
  port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  if "${as[@]}" "$bin/initdb" -D "$dir/data" -A trust -U postgres --no-sync >"$dir/initdb.log" 2>&1 \
     && "${as[@]}" "$bin/pg_ctl" -D "$dir/data" -w -l "$dir/log" \
          -o "-c listen_addresses=127.0.0.1 -c port=$port -c unix_socket_directories=$dir" start >/dev/null 2>&1; then
    export KINVERIFY_TEST_POSTGRES="postgresql://postgres@127.0.0.1:$port/postgres"
    KV_PG_STOP=("${as[@]}" "$bin/pg_ctl" -D "$dir/data" -m fast stop)
    trap '"${KV_PG_STOP[@]}" >/dev/null 2>&1 || true' EXIT
    echo "ci: PostgreSQL $("$bin/postgres" --version | awk '{print $3}') on 127.0.0.1:$port"
  else
    echo "ci: PostgreSQL could not be started (see $dir); its tests will be skipped"
  fi
}
kv_pg_start
