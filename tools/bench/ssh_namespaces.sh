#!/usr/bin/env bash
# The start-up of a launch over ssh, measured between two network namespaces: host A runs
# `lida bench --ssh` (the launcher and its embedded router), host B an sshd made here (its own
# config, host key and authorized key in a temp dir; the machine's ~/.ssh and /etc/ssh are
# neither read nor written). Prints launch to first cycle over ssh against a local launch.
#
#   sudo tools/bench/ssh_namespaces.sh [path/to/lida] [rounds]
#
# Needs root, iproute2, openssh-server and openssh-client. Everything it makes is removed at
# the end, also on failure or Ctrl-C.
set -euo pipefail
lida=$(realpath "${1:-target/release/lida}")
rounds=${2:-5}
tag="lb$$"
a="${tag}a" b="${tag}b"
dir=$(mktemp -d)
cleanup() {
    [ -f "$dir/sshd.pid" ] && kill "$(cat "$dir/sshd.pid")" 2>/dev/null || true
    ip netns del "$a" 2>/dev/null || true
    ip netns del "$b" 2>/dev/null || true
    rm -rf "$dir"
}
trap cleanup EXIT
ip netns add "$a"
ip netns add "$b"
ip link add "${tag}va" type veth peer name "${tag}vb"
ip link set "${tag}va" netns "$a"
ip link set "${tag}vb" netns "$b"
ip -n "$a" addr add 10.198.0.1/24 dev "${tag}va"
ip -n "$b" addr add 10.198.0.2/24 dev "${tag}vb"
for ns in "$a" "$b"; do
    ip -n "$ns" link set lo up
done
ip -n "$a" link set "${tag}va" up
ip -n "$b" link set "${tag}vb" up
ssh-keygen -q -t ed25519 -N '' -f "$dir/host_key"
ssh-keygen -q -t ed25519 -N '' -f "$dir/id_ed25519"
cp "$dir/id_ed25519.pub" "$dir/authorized_keys"
echo "10.198.0.2 $(cat "$dir/host_key.pub")" > "$dir/known_hosts"
cat > "$dir/sshd_config" <<CONF
Port 22
ListenAddress 10.198.0.2
HostKey $dir/host_key
AuthorizedKeysFile $dir/authorized_keys
PidFile $dir/sshd.pid
StrictModes no
PasswordAuthentication no
KbdInteractiveAuthentication no
UsePAM no
PermitRootLogin prohibit-password
CONF
cat > "$dir/ssh_config" <<CONF
Host bench-b
  HostName 10.198.0.2
  User root
  IdentityFile $dir/id_ed25519
  IdentitiesOnly yes
  UserKnownHostsFile $dir/known_hosts
  GlobalKnownHostsFile /dev/null
  StrictHostKeyChecking yes
CONF
cat > "$dir/placement.toml" <<CONF
[[process]]
components = ["environment"]

[[process]]
components = ["sensory_memory", "pam", "csm", "attention", "global_workspace",
              "procedural_memory", "action_selection", "sms"]
host = "agent-host"

[hosts.agent-host]
ssh = "bench-b"
lida = "$lida"
workdir = "$dir"
CONF
mkdir -p /run/sshd
ip netns exec "$b" /usr/sbin/sshd -f "$dir/sshd_config" -E "$dir/sshd.log"
for _ in $(seq 100); do
    ip netns exec "$a" bash -c 'exec 3<>/dev/tcp/10.198.0.2/22' 2>/dev/null && break
    sleep 0.05
done
ip netns exec "$a" env LIDA_SSH_COMMAND="ssh -F $dir/ssh_config" \
    "$lida" bench --ssh "$dir/placement.toml" --listen tcp/10.198.0.1:7447 --rounds "$rounds"
