#!/bin/sh
# Make the zenoh credentials of the docker-compose deployment: a random password for each
# identity that docker/zenoh/router.json5 names, written to DIR (created, mode 700):
#   DIR/users              the router's dictionary, one `user:password` line per identity
#   DIR/<user>.password    that identity's password alone (its service's secret)
# The files are mode 644 inside the 700 directory: nobody else on this machine can reach them,
# and the HyReach image's non-root user can read the bind-mounted secrets. Then
#   HYREACH_ZENOH_SECRETS=DIR HYREACH_API_KEY=... docker compose -f docker/docker-compose.yml up
# Never commit DIR. Running it again over an existing DIR is refused (delete it to rotate).
set -eu

IDENTITIES="gateway arm perception planning control"

if [ "$#" -ne 1 ]; then
    echo "usage: $0 DIR" >&2
    exit 2
fi
dir=$1
if [ -e "$dir/users" ]; then
    echo "$dir/users exists: remove $dir first to make new credentials" >&2
    exit 1
fi

random_password() {
    if command -v openssl >/dev/null 2>&1; then
        openssl rand -hex 24
    else
        od -An -N24 -tx1 /dev/urandom | tr -d ' \n'
        echo
    fi
}

umask 077
mkdir -p "$dir"
chmod 700 "$dir"
: >"$dir/users"
for user in $IDENTITIES; do
    password=$(random_password)
    printf '%s:%s\n' "$user" "$password" >>"$dir/users"
    printf '%s\n' "$password" >"$dir/$user.password"
    chmod 644 "$dir/$user.password"
done
chmod 644 "$dir/users"
echo "zenoh credentials for: $IDENTITIES"
echo "in $dir; now: export HYREACH_ZENOH_SECRETS=$(cd "$dir" && pwd)"
