//! Connection strings, pymavlink/mavutil style: `SCHEME:REST`.
//!
//! | string | meaning |
//! |---|---|
//! | `tcp:HOST:PORT` (`tcpout:`) | connect to a TCP server (a vehicle, SITL, MAVProxy) |
//! | `tcpin:ADDR:PORT` | listen for TCP clients (a vehicle, as SITL does) |
//! | `udpin:ADDR:PORT` (`udp:`) | listen on UDP; answer whoever sends |
//! | `udpout:ADDR:PORT` | send UDP to a peer |
//! | `serial:DEVICE:BAUD` | a serial port |

use std::fmt;

/// A parsed connection string.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Address {
    TcpOut(String),
    TcpIn(String),
    UdpIn(String),
    UdpOut(String),
    Serial { device: String, baud: u32 },
}

/// Why a connection string was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AddressError {
    #[error("{0:?}: a connection string looks like tcp:HOST:PORT, tcpin:ADDR:PORT, udpin:ADDR:PORT, udpout:ADDR:PORT or serial:DEVICE:BAUD")]
    Syntax(String),
    #[error("{url:?}: unsupported connection scheme {scheme:?} (use tcp:, tcpin:, udpin:, udpout: or serial:DEVICE:BAUD)")]
    Scheme { url: String, scheme: String },
    #[error("{0:?}: expected HOST:PORT with a port number")]
    HostPort(String),
    #[error("{0:?}: expected serial:DEVICE:BAUD with a baud rate")]
    Serial(String),
    #[error("{url:?}: a {kind} connection is not {role} ({hint})")]
    Role {
        url: String,
        role: &'static str,
        kind: &'static str,
        hint: &'static str,
    },
}

fn host_port(url: &str, rest: &str) -> Result<String, AddressError> {
    match rest.rsplit_once(':') {
        Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok() => {
            Ok(rest.to_owned())
        }
        _ => Err(AddressError::HostPort(url.to_owned())),
    }
}

impl Address {
    /// Parses a connection string. `tcp:` is a client connection and `udp:` a listening
    /// socket, as in pymavlink.
    pub fn parse(url: &str) -> Result<Address, AddressError> {
        let (scheme, rest) = url
            .split_once(':')
            .ok_or_else(|| AddressError::Syntax(url.to_owned()))?;
        Ok(match scheme {
            "tcp" | "tcpout" => Address::TcpOut(host_port(url, rest)?),
            "tcpin" => Address::TcpIn(host_port(url, rest)?),
            "udp" | "udpin" => Address::UdpIn(host_port(url, rest)?),
            "udpout" => Address::UdpOut(host_port(url, rest)?),
            "serial" => {
                let (device, baud) = rest
                    .rsplit_once(':')
                    .ok_or_else(|| AddressError::Serial(url.to_owned()))?;
                let baud = baud
                    .parse()
                    .map_err(|_| AddressError::Serial(url.to_owned()))?;
                if device.is_empty() {
                    return Err(AddressError::Serial(url.to_owned()));
                }
                Address::Serial {
                    device: device.to_owned(),
                    baud,
                }
            }
            other => {
                return Err(AddressError::Scheme {
                    url: url.to_owned(),
                    scheme: other.to_owned(),
                })
            }
        })
    }

    fn kind(&self) -> &'static str {
        match self {
            Address::TcpOut(_) => "tcp (client)",
            Address::TcpIn(_) => "tcpin (listening)",
            Address::UdpIn(_) => "udpin (listening)",
            Address::UdpOut(_) => "udpout",
            Address::Serial { .. } => "serial",
        }
    }

    /// The address for a client (the agent, a ground station): anything but `tcpin:`.
    pub fn for_client(url: &str) -> Result<Address, AddressError> {
        let a = Address::parse(url)?;
        if matches!(a, Address::TcpIn(_)) {
            return Err(AddressError::Role {
                url: url.to_owned(),
                role: "usable by a client",
                kind: a.kind(),
                hint: "connect with tcp:HOST:PORT to a vehicle that listens",
            });
        }
        Ok(a)
    }

    /// The address for a vehicle endpoint (`xcell-sim --endpoint`): it listens on TCP
    /// (`tcpin:`; `tcp:` is taken as the same, as SITL's `--serial0 tcp:5760` means listen)
    /// or streams to a UDP peer (`udpout:`; `udp:` the same, as SITL's `udp:` output).
    pub fn for_vehicle(url: &str) -> Result<Address, AddressError> {
        let role = |a: &Address| AddressError::Role {
            url: url.to_owned(),
            role: "a vehicle endpoint",
            kind: a.kind(),
            hint: "tcpin:ADDR:PORT listens, udpout:ADDR:PORT streams to a peer",
        };
        let listening_udp = url.starts_with("udpin:");
        if url.starts_with("serial:") {
            return Err(AddressError::Role {
                url: url.to_owned(),
                role: "a vehicle endpoint",
                kind: "serial",
                hint: "tcpin:ADDR:PORT listens, udpout:ADDR:PORT streams to a peer",
            });
        }
        match Address::parse(url)? {
            Address::TcpOut(hp) | Address::TcpIn(hp) => Ok(Address::TcpIn(hp)),
            Address::UdpIn(hp) if !listening_udp => Ok(Address::UdpOut(hp)),
            a @ Address::UdpOut(_) => Ok(a),
            a => Err(role(&a)),
        }
    }

    /// The `mavlink` crate's connection string for this address.
    pub fn to_crate(&self) -> String {
        match self {
            Address::TcpOut(hp) => format!("tcpout:{hp}"),
            Address::TcpIn(hp) => format!("tcpin:{hp}"),
            Address::UdpIn(hp) => format!("udpin:{hp}"),
            Address::UdpOut(hp) => format!("udpout:{hp}"),
            Address::Serial { device, baud } => format!("serial:{device}:{baud}"),
        }
    }
}

impl fmt::Display for Address {
    /// The pymavlink form (`tcp:` for a client TCP connection).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Address::TcpOut(hp) => write!(f, "tcp:{hp}"),
            other => f.write_str(&other.to_crate()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pymavlink_strings_parse_and_each_side_takes_its_roles() {
        assert_eq!(
            Address::parse("tcp:127.0.0.1:5760"),
            Ok(Address::TcpOut("127.0.0.1:5760".into()))
        );
        assert_eq!(
            Address::parse("udp:0.0.0.0:14550").unwrap().to_crate(),
            "udpin:0.0.0.0:14550"
        );
        assert_eq!(
            Address::parse("serial:/dev/ttyUSB0:57600"),
            Ok(Address::Serial {
                device: "/dev/ttyUSB0".into(),
                baud: 57600
            })
        );
        assert_eq!(
            Address::parse("tcp:127.0.0.1:5760").unwrap().to_string(),
            "tcp:127.0.0.1:5760"
        );
        for bad in [
            "tcp:5760",
            "tcp:host:port",
            "serial:/dev/ttyS0",
            "bogus:1:2",
            "nothing",
        ] {
            assert!(Address::parse(bad).is_err(), "{bad}");
        }
        assert!(Address::for_client("tcpin:0.0.0.0:5760").is_err());
        assert_eq!(
            Address::for_vehicle("tcp:0.0.0.0:5760"),
            Ok(Address::TcpIn("0.0.0.0:5760".into()))
        );
        assert_eq!(
            Address::for_vehicle("udp:127.0.0.1:14550"),
            Ok(Address::UdpOut("127.0.0.1:14550".into()))
        );
        assert!(Address::for_vehicle("udpin:0.0.0.0:14550").is_err());
        let e = Address::for_vehicle("serial:/dev/ttyS0:57600")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("vehicle endpoint") && e.contains("tcpin:"),
            "{e}"
        );
    }
}
