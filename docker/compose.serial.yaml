# A real GRBL controller (grbl, grblHAL, FluidNC) on a USB serial port instead of the
# simulator (README, "Deploy"):
#   docker compose -f docker/compose.yaml -f docker/compose.serial.yaml up -d
#   SHUFA_SERIAL_DEVICE  the host's device (default /dev/ttyUSB0; a stable name is
#                        /dev/serial/by-id/usb-...); inside the container it is /dev/ttyUSB0
#   SHUFA_SERIAL_BAUD    the controller's rate (default 115200)
#   SHUFA_SERIAL_GROUP   the group that owns the device on the host (`stat -c %g DEVICE`;
#                        default 20, dialout on Debian and Ubuntu)
services:
  server:
    environment:
      SHUFA_CONTROLLER: serial:///dev/ttyUSB0?baud=${SHUFA_SERIAL_BAUD:-115200}
    devices:
      - ${SHUFA_SERIAL_DEVICE:-/dev/ttyUSB0}:/dev/ttyUSB0
    group_add:
      - "${SHUFA_SERIAL_GROUP:-20}"
