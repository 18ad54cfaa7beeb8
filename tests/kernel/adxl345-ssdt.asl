// SPDX-License-Identifier: MIT
// For the real-kernel test of the iio backend: an ACPI table that describes an ADXL345 ("ADS0345", the
// _HID Debian's adxl345_i2c matches) at 0x53 on the q35 machine's SMBus controller (00:1f.3, which QEMU's
// DSDT names \_SB.PCI0.SFB). QEMU puts 256-byte EEPROMs at 0x50..0x57 there: the one at 0x53 is the
// part's register file. Debian 6.1's adxl345 core takes the part's type from firmware match data, so it
// refuses a device made through new_device (-EINVAL); this table is the firmware. Passed to QEMU with
// -acpitable after `iasl` (acpica-tools) compiles it.
DefinitionBlock ("", "SSDT", 2, "ACCELD", "ADXL345", 0x00000001)
{
    External (\_SB.PCI0.SFB, DeviceObj)
    Scope (\_SB.PCI0.SFB)
    {
        Device (ACCL)
        {
            Name (_HID, "ADS0345")
            Name (_UID, Zero)
            Name (_CRS, ResourceTemplate ()
            {
                I2cSerialBusV2 (0x0053, ControllerInitiated, 100000, AddressingMode7Bit,
                    "\\_SB.PCI0.SFB", 0x00, ResourceConsumer, , Exclusive, )
            })
        }
    }
}
