#!/bin/sh
# Installs the UVDAR dissector for this user: copies uvdar.lua into Wireshark's personal
# Lua plugin folder (the one `tshark -G folders` names; ~/.local/lib/wireshark/plugins
# without tshark), or into the folder given as the first argument. Restart Wireshark (or
# Analyze > Reload Lua Plugins) to load it.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
dir=${1:-}
if [ -z "$dir" ] && command -v tshark >/dev/null 2>&1; then
  dir=$(tshark -G folders 2>/dev/null | sed -n 's/^Personal Lua Plugins:[[:space:]]*//p')
fi
dir=${dir:-$HOME/.local/lib/wireshark/plugins}
install -D -m 644 "$here/uvdar.lua" "$dir/uvdar.lua"
echo "installed $dir/uvdar.lua"
